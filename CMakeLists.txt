cmake_minimum_required(VERSION 3.24)
project(xsq VERSION 1.0.0 LANGUAGES C CXX
        DESCRIPTION "Similarity-based tabular reinforcement learning (XSQ-Learning)")

# compile_commands.json in the build folder, for clang-tidy (ctest's lint.clang_tidy) and editors,
# unless -DCMAKE_EXPORT_COMPILE_COMMANDS=OFF is given. (CMake always puts the variable in the cache,
# empty when neither the command line nor the environment set it, so "not set" is the empty value.)
if("${CMAKE_EXPORT_COMPILE_COMMANDS}" STREQUAL "")
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()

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
option(XSQ_BUILD_APPS "Build the installed tools xsq-experiment and xsq-plugins" ON)
option(XSQ_BUILD_EXAMPLES "Build the examples" ON)
option(XSQ_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(XSQ_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(XSQ_TSAN "Build with ThreadSanitizer" OFF)
option(XSQ_BUILD_DOCS "Build the API reference (Doxygen) and the documentation site (Sphinx, docs/)" ON)
option(XSQ_FUZZ "Link the fuzz targets (tests/fuzz) with libFuzzer; needs clang" OFF)
option(XSQ_BUILD_RUST "Build and test the Rust binding (bindings/rust) with Debian's rustc and cargo" ON)
option(XSQ_BUILD_GO "Build and test the Go binding (bindings/go) with Debian's golang-go" ON)

include(GNUInstallDirs)
include(cmake/XsqDependencies.cmake)

set(XSQ_WARNINGS -Wall -Wextra)
if(XSQ_WERROR)
  list(APPEND XSQ_WARNINGS -Werror)
endif()
# Every number the library computes is the same on every machine and with any -march: no
# multiply-add is contracted into an FMA (g++ contracts by default in C++ mode whenever the target
# has FMA, e.g. with -march=native; an FMA rounds once where a multiply and an add round twice).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-ffp-contract=off)
endif()
if(XSQ_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
if(XSQ_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(XSQ_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "XSQ_FUZZ needs clang (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}.\n"
                        "Install it with:  apt-get install clang\n"
                        "and configure with CC=clang CXX=clang++ (.ci/sanitize fuzz does).")
  endif()
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS -fsanitize=fuzzer)
  set(CMAKE_REQUIRED_LINK_OPTIONS -fsanitize=fuzzer)
  check_cxx_source_compiles("
    #include <cstddef>
    #include <cstdint>
    extern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }"
    XSQ_HAVE_LIBFUZZER)
  unset(CMAKE_REQUIRED_FLAGS)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
  if(NOT XSQ_HAVE_LIBFUZZER)
    message(FATAL_ERROR "XSQ_FUZZ: clang cannot link with -fsanitize=fuzzer: its runtime is missing.\n"
                        "Install it with:  apt-get install libclang-rt-14-dev")
  endif()
  # Coverage feedback for libFuzzer in every library the targets link; the targets add the driver.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Every build product lands in one folder, so the shipped plugins sit next to libxsq.so in the
# build tree exactly as they do after install (libdir/xsq/plugins is also scanned).
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(XSQ_PLUGIN_BUILD_DIR ${CMAKE_BINARY_DIR}/lib/xsq/plugins)
set(XSQ_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/xsq/plugins)

if(XSQ_BUILD_TESTS)
  enable_testing()
endif()
# The plugin ABI header (xsq::plugin_abi) first: the core, libxsq and the plugins depend on it.
add_subdirectory(plugins/abi)
add_subdirectory(core)
add_subdirectory(capi)
add_subdirectory(bindings/python)  # installs the Python package
if(XSQ_BUILD_RUST)
  add_subdirectory(bindings/rust)
endif()
if(XSQ_BUILD_GO)
  add_subdirectory(bindings/go)
endif()
add_subdirectory(plugins)
if(XSQ_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(XSQ_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(XSQ_BUILD_DOCS)
  add_subdirectory(docs)
endif()
install(FILES README.md LICENSE CHANGELOG.md CITATION.cff DESTINATION ${CMAKE_INSTALL_DOCDIR})
if(XSQ_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(XSQ_BUILD_BENCHMARKS)
  add_subdirectory(tests/bench)
endif()
