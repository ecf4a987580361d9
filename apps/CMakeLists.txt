# The installed tools: xsq-experiment (the experiment runner, the paper reproduction) and
# xsq-plugins (the plugin inspector). Built unless -DXSQ_BUILD_APPS=OFF.
add_subdirectory(xsq-experiment)
add_subdirectory(xsq-plugins)
