# The conformance suite (README.md here): one description, scenarios.txt, run by a driver per
# language. This folder holds the C and Python drivers' tests; the Rust and Go ones are added by
# bindings/rust and bindings/go (so they exist exactly when those bindings are built).
set(XSQ_CONFORMANCE_SCENARIOS ${CMAKE_CURRENT_SOURCE_DIR}/scenarios.txt)

add_executable(xsq_conformance driver.c)
target_link_libraries(xsq_conformance PRIVATE xsq::xsq)
target_compile_options(xsq_conformance PRIVATE ${XSQ_WARNINGS})
add_test(NAME conformance.c COMMAND xsq_conformance check ${XSQ_CONFORMANCE_SCENARIOS})
set_tests_properties(conformance.c PROPERTIES LABELS conformance)

if(XSQ_PYTHON)
  add_test(NAME conformance.python
    COMMAND ${XSQ_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/driver.py ${XSQ_CONFORMANCE_SCENARIOS})
  set(xsq_conformance_python_env "PYTHONPATH=${PROJECT_SOURCE_DIR}/bindings/python"
      "XSQ_LIBRARY=$<TARGET_FILE:xsq>" ${XSQ_PYTHON_SANITIZER_ENV})
  set_tests_properties(conformance.python PROPERTIES LABELS "conformance;python"
    ENVIRONMENT "${xsq_conformance_python_env}")
endif()
