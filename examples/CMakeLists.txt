# Small programs a user copies from. Each examples/<folder>/ with a CMakeLists.txt is added, except
# custom_plugin/, which builds on its own against an installed libxsq (tests/plugins builds it).
add_executable(xsq_train_q train_q.c)
target_link_libraries(xsq_train_q PRIVATE xsq::xsq)
target_compile_options(xsq_train_q PRIVATE ${XSQ_WARNINGS})

file(GLOB XSQ_EXAMPLE_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${XSQ_EXAMPLE_DIRS})
  get_filename_component(name ${dir} NAME)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt AND NOT name STREQUAL "custom_plugin")
    add_subdirectory(${dir})
  endif()
endforeach()

# README.md's worked example, built (and run by ctest) so the README stays true.
add_executable(xsq_readme_example readme_example.c)
target_link_libraries(xsq_readme_example PRIVATE xsq::xsq)
target_compile_options(xsq_readme_example PRIVATE ${XSQ_WARNINGS})
if(XSQ_BUILD_TESTS)
  add_test(NAME examples.readme_example COMMAND xsq_readme_example)
  set_tests_properties(examples.readme_example PROPERTIES PASS_REGULAR_EXPRESSION "greedy return")
  add_test(NAME examples.train_q COMMAND xsq_train_q 1 0 20000)
  set_tests_properties(examples.train_q PROPERTIES PASS_REGULAR_EXPRESSION "greedy return")
endif()
