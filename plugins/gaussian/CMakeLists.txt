# The shipped similarity plugin libxsq_gaussian.so (see gaussian.c for its definition and parameters).
include(${PROJECT_SOURCE_DIR}/plugins/common/XsqPlugin.cmake)
xsq_add_plugin(NAME gaussian SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/gaussian.c)
