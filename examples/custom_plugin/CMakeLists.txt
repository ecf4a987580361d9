# A similarity plugin of your own, built against an installed libxsq:
#
#   cmake -S examples/custom_plugin -B build-custom -DCMAKE_PREFIX_PATH=<libxsq prefix>
#   cmake --build build-custom
#   XSQ_PLUGIN_PATH=$PWD/build-custom build-custom/custom_plugin_demo
#
# The plugin (libxsq_manhattan.so) needs only the header xsq/sys/plugin.h: it does not link libxsq.
# The demo program links libxsq (xsq::xsq) and finds the plugin through XSQ_PLUGIN_PATH.
cmake_minimum_required(VERSION 3.18)
project(xsq_custom_plugin LANGUAGES C)

find_package(xsq 1.0 REQUIRED)

# The plugin: a MODULE named libxsq_<name>.so, hidden visibility, only xsq_plugin_entry exported,
# every symbol resolved at link time (-z defs), no libxsq: only the header target xsq::plugin_abi.
add_library(xsq_manhattan MODULE manhattan.c)
set_target_properties(xsq_manhattan PROPERTIES
  PREFIX "lib" OUTPUT_NAME "xsq_manhattan" SUFFIX ".so"
  C_STANDARD 99 C_VISIBILITY_PRESET hidden
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/manhattan.map)
target_link_options(xsq_manhattan PRIVATE
  -Wl,-z,defs -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/manhattan.map)
# xsq::plugin_abi is the plugin headers alone, xsq/sys/plugin.h and xsq/pair.h (no library to link).
target_link_libraries(xsq_manhattan PRIVATE xsq::plugin_abi m)

# The program that uses it.
add_executable(custom_plugin_demo demo.c)
set_target_properties(custom_plugin_demo PROPERTIES C_STANDARD 99)
target_link_libraries(custom_plugin_demo PRIVATE xsq::xsq)
