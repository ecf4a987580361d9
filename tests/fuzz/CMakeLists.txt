# Fuzz targets (libFuzzer entry points LLVMFuzzerTestOneInput), one per parser of outside input:
# maps, MDP files, configuration values, the shipped plugins' parameter texts, the runner's part
# files, agent checkpoints, environment specifications ("name:param=value,..."). Seed corpora in
# corpus/<target>/.
#
# - In every build the targets are linked with fuzz_replay.cpp and ctest replays their corpus
#   (fuzz.<target>.replay): the seeds and every input a fuzzing run found stay regression tests.
# - With -DXSQ_FUZZ=ON and clang (.ci/sanitize fuzz) they are linked with libFuzzer and
#   AddressSanitizer + UndefinedBehaviorSanitizer, and ctest runs each for a few seconds
#   (fuzz.<target>.smoke, label fuzz) on a scratch copy of its corpus. A long run by hand:
#     build-fuzz/bin/fuzz_mdp -max_total_time=3600 build-fuzz/tests/fuzz/work/mdp
set(XSQ_FUZZ_TARGETS map mdp config plugin_params part checkpoint environment_spec)
set(XSQ_FUZZ_SMOKE_SECONDS 5 CACHE STRING "Seconds of each fuzz target's smoke run (XSQ_FUZZ)")
foreach(target ${XSQ_FUZZ_TARGETS})
  if(XSQ_FUZZ)
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${target} fuzz_${target}.cpp fuzz_replay.cpp)
  endif()
  target_link_libraries(fuzz_${target} PRIVATE xsq::core)
  target_compile_options(fuzz_${target} PRIVATE ${XSQ_WARNINGS})
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  if(XSQ_FUZZ)
    set(work ${CMAKE_CURRENT_BINARY_DIR}/work/${target})
    add_test(NAME fuzz.${target}.smoke
      COMMAND ${CMAKE_COMMAND} -E env
              sh -c "rm -rf \"$2\" && mkdir -p \"$2\" && cp \"$3\"/* \"$2\"/ && \"$1\" -max_total_time=$4 -seed=1 -print_final_stats=1 \"$2\""
              sh $<TARGET_FILE:fuzz_${target}> ${work} ${corpus} ${XSQ_FUZZ_SMOKE_SECONDS})
    set_tests_properties(fuzz.${target}.smoke PROPERTIES LABELS fuzz TIMEOUT 300)
  else()
    add_test(NAME fuzz.${target}.replay COMMAND fuzz_${target} ${corpus})
    set_tests_properties(fuzz.${target}.replay PROPERTIES LABELS fuzz_replay)
  endif()
endforeach()
target_link_libraries(fuzz_part PRIVATE xsq::experiment)
target_compile_definitions(fuzz_plugin_params PRIVATE XSQ_FUZZ_PLUGIN_DIR="${XSQ_PLUGIN_BUILD_DIR}")
add_dependencies(fuzz_plugin_params xsq_plugin_inverse_distance xsq_plugin_gaussian
                 xsq_plugin_jaccard xsq_plugin_mixed)
