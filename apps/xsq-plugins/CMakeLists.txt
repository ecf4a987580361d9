# xsq-plugins: lists what a plugin scan finds and refuses, and checks one similarity
# (xsq-plugins check NAME [PARAMS]). Installed into bin/, finding libxsq through its RPATH.
add_executable(xsq-plugins xsq_plugins.c)
target_link_libraries(xsq-plugins PRIVATE xsq::xsq)
target_compile_options(xsq-plugins PRIVATE ${XSQ_WARNINGS})
set_target_properties(xsq-plugins PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS xsq-plugins RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
