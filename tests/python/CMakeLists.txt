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
set_tests_properties(python.binding PROPERTIES LABELS python
  ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/bindings/python;XSQ_LIBRARY=$<TARGET_FILE:xsq>")
