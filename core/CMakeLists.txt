# The C++ core, a static PIC library linked into libxsq.so (and directly by the GoogleTest suite).
# Sources in subfolders are compiled too: src/algorithms/ (one file per algorithm), src/plugins/
# (the plugin loader, the plugin-backed similarity and the contract check).
file(GLOB_RECURSE XSQ_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(xsq_core STATIC ${XSQ_CORE_SOURCES})
target_include_directories(xsq_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(xsq_core PUBLIC Eigen3::Eigen Threads::Threads ${CMAKE_DL_LIBS})
# The plugin ABI (xsq/plugin.h), used by the loader only: none of the core's headers include it.
target_link_libraries(xsq_core PRIVATE xsq::plugin_abi)
target_compile_options(xsq_core PRIVATE ${XSQ_WARNINGS})
target_compile_definitions(xsq_core PRIVATE
  XSQ_INSTALL_PLUGIN_DIR="${CMAKE_INSTALL_FULL_LIBDIR}/xsq/plugins"
  XSQ_INSTALL_PROBE="${CMAKE_INSTALL_FULL_LIBDIR}/xsq/xsq-plugin-probe"
  XSQ_CORE_VERSION="${PROJECT_VERSION}")

# What the rest of the build links: the whole core archive. Algorithms, environments and key groups
# register themselves from files that nothing references by name; linked member by member, such a
# file would be dropped.
add_library(xsq_core_whole INTERFACE)
target_link_libraries(xsq_core_whole INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,xsq_core>")
add_library(xsq::core ALIAS xsq_core_whole)

# The experiment protocol library (xsq::experiment), beside the core but not part of it.
add_subdirectory(experiment)

# The out-of-process plugin probe (core/src/plugins/probe.hpp): a small program beside libxsq.so
# (lib/xsq/xsq-plugin-probe in the build tree and the install tree) that the loader runs on a file
# before it dlopens it.
add_executable(xsq-plugin-probe probe/xsq_plugin_probe.c)
target_link_libraries(xsq-plugin-probe PRIVATE xsq::plugin_abi ${CMAKE_DL_LIBS})
target_compile_options(xsq-plugin-probe PRIVATE ${XSQ_WARNINGS})
set_target_properties(xsq-plugin-probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/xsq)
install(TARGETS xsq-plugin-probe RUNTIME DESTINATION ${CMAKE_INSTALL_LIBDIR}/xsq)
add_dependencies(xsq_core xsq-plugin-probe)
