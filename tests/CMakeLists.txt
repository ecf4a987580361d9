add_subdirectory(core)
add_subdirectory(capi)
# Debian's interpreter, for the Python binding's tests (python) and the install test (plugins), and
# what it needs in its environment to load a sanitized libxsq.
find_program(XSQ_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
set(XSQ_PYTHON_SANITIZER_ENV)
if(XSQ_SANITIZE)
  # A sanitized libxsq in an uninstrumented interpreter: the ASan runtime must be loaded first, and
  # the interpreter's own allocations at exit are not ours to report.
  # libstdc++ too, or ASan's __cxa_throw interceptor finds no real __cxa_throw.
  execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libasan.so
                  OUTPUT_VARIABLE xsq_libasan OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so.6
                  OUTPUT_VARIABLE xsq_libstdcxx OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(XSQ_PYTHON_SANITIZER_ENV "LD_PRELOAD=${xsq_libasan} ${xsq_libstdcxx}" "ASAN_OPTIONS=detect_leaks=0")
elseif(XSQ_TSAN)
  # Likewise for ThreadSanitizer: its runtime is preloaded so that it starts with the interpreter.
  execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libtsan.so
                  OUTPUT_VARIABLE xsq_libtsan OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so.6
                  OUTPUT_VARIABLE xsq_libstdcxx OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(XSQ_PYTHON_SANITIZER_ENV "LD_PRELOAD=${xsq_libtsan} ${xsq_libstdcxx}")
endif()

# Optional suites, each owning its folder: plugins (fixture plugins, install test), runner
# (xsq-experiment end to end), python (the ctypes binding), fuzz (the parsers' fuzz targets),
# checkpoint (kill -9 during checkpoint saves), docs (the worked examples of docs/adding-an-*.md;
# the documentation site in headless Chromium),
# readme (README.md short, its examples run, every old section at home in docs/),
# conformance (the scenarios every binding runs, tests/conformance/README.md), abi (the ABI
# against its baselines, with libabigail: tests/abi/CMakeLists.txt), packaging (the Rust and Go
# bindings from copies outside the tree, against an install), lint (clang-tidy, flake8, commit
# subjects: tests/lint/CMakeLists.txt).
foreach(suite plugins runner python fuzz checkpoint docs readme conformance abi packaging lint)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/CMakeLists.txt)
    add_subdirectory(${suite})
  endif()
endforeach()

# One release number everywhere (CMakeLists.txt, CITATION.cff, the bindings, CHANGELOG.md).
add_test(NAME version.files
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_versions.cmake)

# The sources are formatted with the repository's .clang-format (when clang-format is installed).
find_program(XSQ_CLANG_FORMAT NAMES clang-format clang-format-14)
if(XSQ_CLANG_FORMAT)
  add_test(NAME format.clang_format
    COMMAND ${CMAKE_COMMAND} -DCLANG_FORMAT=${XSQ_CLANG_FORMAT} -DROOT=${PROJECT_SOURCE_DIR}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_format.cmake)
  set_tests_properties(format.clang_format PROPERTIES LABELS format)
endif()

# No test touches the user's plugin probe cache (~/.cache/xsq): ctest points XSQ_PLUGIN_CACHE at
# a file of the build tree for every test (unless it is set already), so the cache is exercised by
# many processes at once and the tests that count probes set their own.
file(WRITE ${CMAKE_BINARY_DIR}/xsq-test-environment.cmake
  "if(NOT DEFINED ENV{XSQ_PLUGIN_CACHE})\n"
  "  set(ENV{XSQ_PLUGIN_CACHE} \"${CMAKE_BINARY_DIR}/Testing/xsq-cache/probe-cache-v1\")\n"
  "endif()\n")
set_property(DIRECTORY ${PROJECT_SOURCE_DIR} APPEND PROPERTY TEST_INCLUDE_FILES
  ${CMAKE_BINARY_DIR}/xsq-test-environment.cmake)
