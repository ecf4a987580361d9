# xsq_add_plugin(NAME <name> SOURCES <files...> [OUTPUT_DIRECTORY <dir>] [VERSION_SCRIPT <file>]
#                [NO_INSTALL] [DEFINITIONS <defs...>])
#
# Builds the similarity plugin libxsq_<name>.so (target xsq_plugin_<name>) the way every plugin
# must be built: a MODULE library with hidden visibility, exporting only xsq_plugin_entry (linker
# version script), linked with -Wl,-z,defs and never against libxsq: its only dependency is the
# header-only xsq::plugin_abi (xsq/sys/plugin.h). By default it is written to
# XSQ_PLUGIN_BUILD_DIR (build/lib/xsq/plugins, scanned with no configuration) and installed into
# XSQ_PLUGIN_INSTALL_DIR (lib/xsq/plugins under the prefix).
set(XSQ_PLUGIN_COMMON_DIR ${CMAKE_CURRENT_LIST_DIR})

function(xsq_add_plugin)
  cmake_parse_arguments(ARG "NO_INSTALL" "NAME;OUTPUT_DIRECTORY;VERSION_SCRIPT;TARGET"
                        "SOURCES;DEFINITIONS" ${ARGN})
  if(NOT ARG_NAME OR NOT ARG_SOURCES)
    message(FATAL_ERROR "xsq_add_plugin: NAME and SOURCES are required")
  endif()
  if(NOT ARG_OUTPUT_DIRECTORY)
    set(ARG_OUTPUT_DIRECTORY ${XSQ_PLUGIN_BUILD_DIR})
  endif()
  if(NOT ARG_VERSION_SCRIPT)
    set(ARG_VERSION_SCRIPT ${XSQ_PLUGIN_COMMON_DIR}/plugin.map)
  endif()
  if(NOT ARG_TARGET)
    set(ARG_TARGET xsq_plugin_${ARG_NAME})
  endif()
  add_library(${ARG_TARGET} MODULE ${ARG_SOURCES})
  set_target_properties(${ARG_TARGET} PROPERTIES
    PREFIX "lib"
    OUTPUT_NAME "xsq_${ARG_NAME}"
    SUFFIX ".so"
    LIBRARY_OUTPUT_DIRECTORY ${ARG_OUTPUT_DIRECTORY}
    C_VISIBILITY_PRESET hidden
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    LINK_DEPENDS ${ARG_VERSION_SCRIPT})
  target_include_directories(${ARG_TARGET} PRIVATE ${XSQ_PLUGIN_COMMON_DIR})
  target_compile_options(${ARG_TARGET} PRIVATE ${XSQ_WARNINGS})
  if(ARG_DEFINITIONS)
    target_compile_definitions(${ARG_TARGET} PRIVATE ${ARG_DEFINITIONS})
  endif()
  # -z,defs: every symbol resolved at link time. Not in the libFuzzer build (XSQ_FUZZ), where
  # clang leaves the sanitizer and coverage runtime to the fuzz program that loads the plugin.
  if(XSQ_FUZZ)
    target_link_options(${ARG_TARGET} PRIVATE -Wl,--version-script=${ARG_VERSION_SCRIPT})
  else()
    target_link_options(${ARG_TARGET} PRIVATE
      -Wl,-z,defs -Wl,--version-script=${ARG_VERSION_SCRIPT})
  endif()
  target_link_libraries(${ARG_TARGET} PRIVATE xsq::plugin_abi m)
  if(NOT ARG_NO_INSTALL)
    install(TARGETS ${ARG_TARGET} LIBRARY DESTINATION ${XSQ_PLUGIN_INSTALL_DIR})
  endif()
endfunction()
