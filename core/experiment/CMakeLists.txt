# xsq::experiment: the experiment protocol of docs/protocol.md as a static library (the plan, the
# job list, the pool, the metric, the statistics of Tables 3-5, the paper's figures reader, the
# shard parts, resume, status and merge, and the writers of runs.csv, summary.json and tables.md).
# Used by the runner apps/xsq-experiment and the core tests; libxsq.so links it for what its
# experimental tier exports (the metric), the linker taking only the members that needs.
file(GLOB XSQ_EXPERIMENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(xsq_experiment STATIC ${XSQ_EXPERIMENT_SOURCES})
add_library(xsq::experiment ALIAS xsq_experiment)
target_include_directories(xsq_experiment PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(xsq_experiment PUBLIC xsq::core)
target_compile_options(xsq_experiment PRIVATE ${XSQ_WARNINGS})
