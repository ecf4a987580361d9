# Every dependency comes from Debian's archive. A missing one stops configure and names the
# package that provides it.
# An optional part may add how to leave it out instead (ARGV3).
function(xsq_require found name package)
  if(NOT ${found})
    message(FATAL_ERROR
      "libxsq needs ${name}, which was not found.\n"
      "Install it with:  apt-get install ${package}${ARGV3}")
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

# The Rust and Go bindings use Debian's toolchains only, looked for in XSQ_TOOLCHAIN_DIR and
# nowhere else, so a rustup or other toolchain earlier on PATH is never picked up.
set(XSQ_TOOLCHAIN_DIR /usr/bin CACHE PATH "Where Debian's rustc, cargo and go are looked for")
if(XSQ_BUILD_RUST)
  find_program(XSQ_RUSTC rustc PATHS ${XSQ_TOOLCHAIN_DIR} NO_DEFAULT_PATH)
  find_program(XSQ_RUSTDOC rustdoc PATHS ${XSQ_TOOLCHAIN_DIR} NO_DEFAULT_PATH)
  find_program(XSQ_CARGO cargo PATHS ${XSQ_TOOLCHAIN_DIR} NO_DEFAULT_PATH)
  set(xsq_rust_off "\nor leave the Rust binding out with -DXSQ_BUILD_RUST=OFF")
  xsq_require(XSQ_RUSTC "rustc (in ${XSQ_TOOLCHAIN_DIR}) for the Rust binding" rustc "${xsq_rust_off}")
  xsq_require(XSQ_RUSTDOC "rustdoc (in ${XSQ_TOOLCHAIN_DIR}) for the Rust binding" rustc "${xsq_rust_off}")
  xsq_require(XSQ_CARGO "cargo (in ${XSQ_TOOLCHAIN_DIR}) for the Rust binding" cargo "${xsq_rust_off}")
endif()
if(XSQ_BUILD_GO)
  find_program(XSQ_GO go PATHS ${XSQ_TOOLCHAIN_DIR} NO_DEFAULT_PATH)
  xsq_require(XSQ_GO "go (in ${XSQ_TOOLCHAIN_DIR}) for the Go binding" golang-go
              "\nor leave the Go binding out with -DXSQ_BUILD_GO=OFF")
  find_program(XSQ_GOFMT gofmt PATHS ${XSQ_TOOLCHAIN_DIR} NO_DEFAULT_PATH)
  xsq_require(XSQ_GOFMT "gofmt (in ${XSQ_TOOLCHAIN_DIR}) for the Go binding's format check"
              golang-go "\nor leave the Go binding out with -DXSQ_BUILD_GO=OFF")
endif()
