# The shipped similarity plugin libxsq_mixed.so (see mixed.c for its definition and parameters).
include(${PROJECT_SOURCE_DIR}/plugins/common/XsqPlugin.cmake)
xsq_add_plugin(NAME mixed SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/mixed.c)
