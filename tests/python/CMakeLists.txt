# The Python binding's pytest suite, with Debian's interpreter (which has python3-pytest).
find_program(XSQ_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(XSQ_PYTHON)
  execute_process(COMMAND ${XSQ_PYTHON} -c "import pytest" RESULT_VARIABLE xsq_no_pytest
                  OUTPUT_QUIET ERROR_QUIET)
endif()
if(NOT XSQ_PYTHON OR xsq_no_pytest)
  message(FATAL_ERROR "The Python binding tests need pytest for /usr/bin/python3.\n"
                      "Install it with:  apt-get install python3-pytest")
endif()
add_test(NAME python.binding
  COMMAND ${XSQ_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
set(xsq_python_env "PYTHONPATH=${PROJECT_SOURCE_DIR}/bindings/python" "XSQ_LIBRARY=$<TARGET_FILE:xsq>"
    "XSQ_INCLUDE_DIR=${PROJECT_SOURCE_DIR}/capi/include"
    "XSQ_TEST_FIXTURE_DIR=${CMAKE_BINARY_DIR}/tests/plugins/fixtures")
if(XSQ_SANITIZE)
  # A sanitized libxsq in an uninstrumented interpreter: the ASan runtime must be loaded first, and
  # the interpreter's own allocations at exit are not ours to report.
  # libstdc++ too, or ASan's __cxa_throw interceptor finds no real __cxa_throw.
  execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libasan.so
                  OUTPUT_VARIABLE xsq_libasan OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so.6
                  OUTPUT_VARIABLE xsq_libstdcxx OUTPUT_STRIP_TRAILING_WHITESPACE)
  list(APPEND xsq_python_env "LD_PRELOAD=${xsq_libasan} ${xsq_libstdcxx}" "ASAN_OPTIONS=detect_leaks=0")
elseif(XSQ_TSAN)
  # Likewise for ThreadSanitizer: its runtime is preloaded so that it starts with the interpreter.
  execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libtsan.so
                  OUTPUT_VARIABLE xsq_libtsan OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so.6
                  OUTPUT_VARIABLE xsq_libstdcxx OUTPUT_STRIP_TRAILING_WHITESPACE)
  list(APPEND xsq_python_env "LD_PRELOAD=${xsq_libtsan} ${xsq_libstdcxx}")
endif()
set_tests_properties(python.binding PROPERTIES LABELS python ENVIRONMENT "${xsq_python_env}")
