# Small programs a user copies from, each built and run by ctest. custom_plugin/ builds on its own
# against an installed libxsq (tests/plugins builds it in-tree and against an install).
add_executable(xsq_train_q train_q.c)
target_link_libraries(xsq_train_q PRIVATE xsq::xsq)
target_compile_options(xsq_train_q PRIVATE ${XSQ_WARNINGS})

# XSQ on scenario 3, every number printed exactly: the reference of the Rust and Go examples.
add_executable(xsq_train_xsq train_xsq.c)
target_link_libraries(xsq_train_xsq PRIVATE xsq::xsq)
target_compile_options(xsq_train_xsq PRIVATE ${XSQ_WARNINGS})

# docs/getting-started/first-c-program.md's example, built (and run by ctest) so the page stays
# true (README.md's own examples: tests/readme).
add_executable(xsq_readme_example readme_example.c)
target_link_libraries(xsq_readme_example PRIVATE xsq::xsq)
target_compile_options(xsq_readme_example PRIVATE ${XSQ_WARNINGS})
if(XSQ_BUILD_TESTS)
  # Each example must exit 0 and learn: its greedy return at the documented optimum (train_q: within
  # 1 of it, and its value-iteration figure equal to it)
  # (scenario 2 with 4 actions: 80; scenario 1 with 8 actions: 94), checked by tests/check_example.cmake.
  add_test(NAME examples.readme_example
    COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:xsq_readme_example> -DOPTIMUM=80 -DTOLERANCE=0
            -P ${PROJECT_SOURCE_DIR}/tests/check_example.cmake)
  add_test(NAME examples.train_q
    COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:xsq_train_q> "-DARGS=1;0;20000" -DOPTIMUM=94
            -DTOLERANCE=1 -P ${PROJECT_SOURCE_DIR}/tests/check_example.cmake)
  set_tests_properties(examples.readme_example examples.train_q PROPERTIES LABELS examples)
endif()
