# Google Benchmark programs (not run by ctest): every tests/bench/bench_*.cpp is one executable.
file(GLOB XSQ_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${XSQ_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE xsq::core benchmark::benchmark)
  # The algorithms' classes (core/src/algorithms/<name>.hpp), which the benchmarks make directly.
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
  target_compile_options(${name} PRIVATE ${XSQ_WARNINGS})
endforeach()
