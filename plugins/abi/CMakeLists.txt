# The similarity plugin ABI: the header xsq/plugin.h alone, as the header-only target
# xsq_plugin_abi (alias xsq::plugin_abi). A plugin needs nothing else; the core (the loader),
# libxsq (whose xsq/registry.h includes it), the shipped plugins, the test fixtures and the tools
# depend on it. Installed as include/xsq/plugin.h and exported as xsq::plugin_abi.
add_library(xsq_plugin_abi INTERFACE)
add_library(xsq::plugin_abi ALIAS xsq_plugin_abi)
target_include_directories(xsq_plugin_abi INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(xsq_plugin_abi PROPERTIES EXPORT_NAME plugin_abi)

install(TARGETS xsq_plugin_abi EXPORT xsqTargets)
install(FILES include/xsq/plugin.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/xsq)
