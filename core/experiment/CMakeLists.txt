# xsq::experiment: the experiment protocol of docs/protocol.md as a static library (the plan, the
# job list, the metric, the statistics of Tables 3-5, the paper's figures reader, the shard parts
# and the writers of runs.csv, summary.json and tables.md). Used by the runner apps/xsq-experiment
# and the core tests; not part of libxsq.so (the C ABI's training call uses the core's training.cpp).
file(GLOB XSQ_EXPERIMENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(xsq_experiment STATIC ${XSQ_EXPERIMENT_SOURCES})
add_library(xsq::experiment ALIAS xsq_experiment)
target_include_directories(xsq_experiment PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(xsq_experiment PUBLIC xsq::core)
target_compile_options(xsq_experiment PRIVATE ${XSQ_WARNINGS})
