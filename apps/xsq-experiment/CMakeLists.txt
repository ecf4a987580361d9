# xsq-experiment: the experiment runner (docs/protocol.md), a command line over the experiment
# library (xsq::experiment, core/experiment). Written to the build's bin/ folder with its data
# beside it (bin/xsq-experiment-plot.py, bin/xsq-experiment-paper-figures.tsv), so the build tree
# runs as installed.
add_executable(xsq-experiment main.cpp cli.cpp)
target_link_libraries(xsq-experiment PRIVATE xsq::experiment)
target_compile_definitions(xsq-experiment PRIVATE XSQ_TOOL_VERSION="${PROJECT_VERSION}")
target_compile_options(xsq-experiment PRIVATE ${XSQ_WARNINGS})
target_compile_definitions(xsq-experiment PRIVATE
  XSQ_EXPERIMENT_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# The similarity algorithms find their plugins in the build tree (lib/xsq/plugins): build them too.
foreach(plugin inverse_distance gaussian jaccard mixed)
  if(TARGET xsq_plugin_${plugin})
    add_dependencies(xsq-experiment xsq_plugin_${plugin})
  endif()
endforeach()

configure_file(plot.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/xsq-experiment-plot.py COPYONLY)
configure_file(paper-figures.tsv ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/xsq-experiment-paper-figures.tsv
               COPYONLY)

# docs/keys.md of the build folder: the reference of every key of this build (generated, never
# committed, so an algorithm or environment added to the tree is listed with no other edit).
add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/docs/keys.md
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/docs
  COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:xsq-experiment>
          -DOUT=${PROJECT_BINARY_DIR}/docs/keys.md -P ${CMAKE_CURRENT_SOURCE_DIR}/keys_reference.cmake
  DEPENDS xsq-experiment ${CMAKE_CURRENT_SOURCE_DIR}/keys_reference.cmake
  COMMENT "Writing the keys reference docs/keys.md"
  VERBATIM)
add_custom_target(xsq_keys_reference ALL DEPENDS ${PROJECT_BINARY_DIR}/docs/keys.md)
install(FILES ${PROJECT_BINARY_DIR}/docs/keys.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

install(TARGETS xsq-experiment RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES plot.py paper-figures.tsv README.md SUMMARY_SCHEMA.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/xsq/xsq-experiment)
install(PROGRAMS slurm_array.sh tune_array.sh DESTINATION ${CMAKE_INSTALL_DATADIR}/xsq/xsq-experiment)
# Map files (docs/gridworld.md): map B, the built-in map, and map A, the first release's.
install(FILES ${PROJECT_SOURCE_DIR}/tests/fixtures/maps/map-a.map
              ${PROJECT_SOURCE_DIR}/tests/fixtures/maps/map-b.map
        DESTINATION ${CMAKE_INSTALL_DATADIR}/xsq/maps)
# Example MDP files (docs/mdp-format.md): FrozenLake 4x4 written by xsq::write_mdp.
install(FILES ${PROJECT_SOURCE_DIR}/tests/fixtures/mdps/frozenlake-4x4.mdp
        DESTINATION ${CMAKE_INSTALL_DATADIR}/xsq/mdps)
