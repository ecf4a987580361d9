cmake_minimum_required(VERSION 3.18)
project(xsq VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Similarity-based tabular reinforcement learning (XSQ-Learning)")

# ABI major: the SONAME is libxsq.so.${XSQ_ABI_VERSION}. Bump only on an incompatible change.
set(XSQ_ABI_VERSION 1)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(XSQ_WERROR "Treat warnings as errors" OFF)
option(XSQ_BUILD_TESTS "Build the test suites" ON)
option(XSQ_BUILD_EXAMPLES "Build the examples" ON)
option(XSQ_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(XSQ_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

include(GNUInstallDirs)
include(cmake/XsqDependencies.cmake)

set(XSQ_WARNINGS -Wall -Wextra)
if(XSQ_WERROR)
  list(APPEND XSQ_WARNINGS -Werror)
endif()
if(XSQ_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# Every build product lands in one folder, so the shipped plugins sit next to libxsq.so in the
# build tree exactly as they do after install (libdir/xsq/plugins is also scanned).
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(XSQ_PLUGIN_BUILD_DIR ${CMAKE_BINARY_DIR}/lib/xsq/plugins)
set(XSQ_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/xsq/plugins)

add_subdirectory(core)
add_subdirectory(capi)
add_subdirectory(plugins)
if(XSQ_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(XSQ_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(XSQ_BUILD_BENCHMARKS)
  add_subdirectory(tests/bench)
endif()
