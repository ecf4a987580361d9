# Every dependency comes from Debian's archive. A missing one stops configure and names the
# package that provides it.
function(xsq_require found name package)
  if(NOT ${found})
    message(FATAL_ERROR
      "libxsq needs ${name}, which was not found.\n"
      "Install it with:  apt-get install ${package}")
  endif()
endfunction()

find_package(Eigen3 3.3 CONFIG QUIET)
xsq_require(Eigen3_FOUND "Eigen 3" libeigen3-dev)

find_package(Threads REQUIRED)

if(XSQ_BUILD_TESTS)
  find_package(GTest CONFIG QUIET)
  if(NOT GTest_FOUND)
    find_package(GTest QUIET)
  endif()
  xsq_require(GTest_FOUND "GoogleTest" libgtest-dev)
  find_package(cmocka CONFIG QUIET)
  if(cmocka_FOUND AND NOT TARGET cmocka::cmocka)
    add_library(cmocka::cmocka UNKNOWN IMPORTED)
    set_target_properties(cmocka::cmocka PROPERTIES
      IMPORTED_LOCATION "${CMOCKA_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${CMOCKA_INCLUDE_DIR}")
  endif()
  xsq_require(cmocka_FOUND "CMocka" libcmocka-dev)
endif()

if(XSQ_BUILD_BENCHMARKS)
  find_package(benchmark CONFIG QUIET)
  xsq_require(benchmark_FOUND "Google Benchmark" libbenchmark-dev)
endif()
