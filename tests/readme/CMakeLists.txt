# README.md stays short and true (label docs):
# - readme.homes: every section of the long README of 1.0.x has a home in docs/ (readme_homes.txt)
#   and README.md has at most 200 lines (readme_homes.py).
# - readme.c_example, readme.python_example: README's two examples, the blocks marked
#   "<!-- example: readme/NAME -->", extracted at build time as written
#   (tests/docs/extract_examples.cmake), the C one compiled against libxsq and both run: each must
#   print a greedy return at most 1 below the optimum it prints (XSQ on scenario 3: 81).
set(xsq_readme ${PROJECT_SOURCE_DIR}/README.md)
set(xsq_readme_dir ${CMAKE_CURRENT_BINARY_DIR}/examples)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${xsq_readme})
add_custom_command(
  OUTPUT ${xsq_readme_dir}/first.c ${xsq_readme_dir}/first.py
  COMMAND ${CMAKE_COMMAND} -DDOCS=${xsq_readme} -DOUT=${xsq_readme_dir}
          -P ${PROJECT_SOURCE_DIR}/tests/docs/extract_examples.cmake
  DEPENDS ${xsq_readme} ${PROJECT_SOURCE_DIR}/tests/docs/extract_examples.cmake
  COMMENT "Extracting README.md's examples"
  VERBATIM)
add_custom_target(xsq_readme_examples ALL DEPENDS ${xsq_readme_dir}/first.c
                                                  ${xsq_readme_dir}/first.py)
add_executable(xsq_readme_first ${xsq_readme_dir}/first.c)
add_dependencies(xsq_readme_first xsq_readme_examples)
target_link_libraries(xsq_readme_first PRIVATE xsq::xsq)
target_compile_options(xsq_readme_first PRIVATE ${XSQ_WARNINGS})

add_test(NAME readme.homes
  COMMAND ${XSQ_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/readme_homes.py ${PROJECT_SOURCE_DIR})
add_test(NAME readme.c_example
  COMMAND ${XSQ_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_example_output.py
          $<TARGET_FILE:xsq_readme_first>)
add_test(NAME readme.python_example
  COMMAND ${XSQ_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_example_output.py
          ${XSQ_PYTHON} ${xsq_readme_dir}/first.py)
set(xsq_readme_python_env "PYTHONPATH=${PROJECT_SOURCE_DIR}/bindings/python"
    "XSQ_LIBRARY=$<TARGET_FILE:xsq>" ${XSQ_PYTHON_SANITIZER_ENV})
set_tests_properties(readme.homes PROPERTIES LABELS docs)
set_tests_properties(readme.c_example PROPERTIES LABELS "docs;examples")
set_tests_properties(readme.python_example PROPERTIES LABELS "docs;examples;python"
  ENVIRONMENT "${xsq_readme_python_env}")
