# The C++ core, a static PIC library linked into libxsq.so (and directly by the GoogleTest suite).
file(GLOB_RECURSE XSQ_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(xsq_core STATIC ${XSQ_CORE_SOURCES})
target_include_directories(xsq_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/capi/include>)   # for xsq/plugin.h only (the plugin ABI)
target_link_libraries(xsq_core PUBLIC Eigen3::Eigen Threads::Threads ${CMAKE_DL_LIBS})
target_compile_options(xsq_core PRIVATE ${XSQ_WARNINGS})
target_compile_definitions(xsq_core PRIVATE
  XSQ_INSTALL_PLUGIN_DIR="${CMAKE_INSTALL_FULL_LIBDIR}/xsq/plugins")

# What the rest of the build links: the whole core archive. Algorithms, environments and key groups
# register themselves from files that nothing references by name; linked member by member, such a
# file would be dropped.
add_library(xsq_core_whole INTERFACE)
target_link_libraries(xsq_core_whole INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,xsq_core>")
add_library(xsq::core ALIAS xsq_core_whole)
