# Small programs a user copies from, each built and run by ctest. custom_plugin/ builds on its own
# against an installed libxsq (tests/plugins builds it in-tree and against an install).
add_executable(xsq_train_q train_q.c)
target_link_libraries(xsq_train_q PRIVATE xsq::xsq)
target_compile_options(xsq_train_q PRIVATE ${XSQ_WARNINGS})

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
