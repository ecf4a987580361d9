# GoogleTest suite for the core: every tests/core/test_*.cpp goes into one executable.
file(GLOB XSQ_CORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(xsq_core_tests ${XSQ_CORE_TEST_SOURCES})
target_link_libraries(xsq_core_tests PRIVATE xsq::core xsq::experiment GTest::gtest_main)
target_compile_options(xsq_core_tests PRIVATE ${XSQ_WARNINGS})
# The benchmarks' hand-written baselines (tests/bench/minimal_loops.hpp), tested for equality, and
# the algorithms' classes (core/src/algorithms/<name>.hpp), which the tests make directly.
target_include_directories(xsq_core_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/bench
                                                  ${PROJECT_SOURCE_DIR}/core/src)
target_compile_definitions(xsq_core_tests PRIVATE
  XSQ_TEST_FIXTURES="${PROJECT_SOURCE_DIR}/tests/fixtures"
  XSQ_TEST_PLUGIN_DIR="${XSQ_PLUGIN_BUILD_DIR}"
  XSQ_PAPER_FIGURES="${PROJECT_SOURCE_DIR}/apps/xsq-experiment/paper-figures.tsv"
)
include(GoogleTest)
gtest_discover_tests(xsq_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS core)
