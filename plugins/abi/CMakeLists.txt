# The similarity plugin ABI: the headers xsq/sys/plugin.h (the plugin author's declarations) and
# xsq/pair.h (the state-action pair, shared with the client's xsq/registry.h), plus xsq/plugin.h,
# the old spelling that includes xsq/sys/plugin.h, as the header-only target xsq_plugin_abi (alias
# xsq::plugin_abi). A plugin needs nothing else; the core (the loader), libxsq (whose
# xsq/registry.h includes xsq/pair.h), the shipped plugins, the test fixtures and the tools depend
# on it. Installed under include/xsq/ and exported as xsq::plugin_abi.
add_library(xsq_plugin_abi INTERFACE)
add_library(xsq::plugin_abi ALIAS xsq_plugin_abi)
target_include_directories(xsq_plugin_abi INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(xsq_plugin_abi PROPERTIES EXPORT_NAME plugin_abi)

install(TARGETS xsq_plugin_abi EXPORT xsqTargets)
install(FILES include/xsq/plugin.h include/xsq/pair.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/xsq)
install(FILES include/xsq/sys/plugin.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/xsq/sys)
