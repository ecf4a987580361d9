# The shipped similarity plugin libxsq_inverse_distance.so (see inverse_distance.c for its definition and parameters).
include(${PROJECT_SOURCE_DIR}/plugins/common/XsqPlugin.cmake)
xsq_add_plugin(NAME inverse_distance SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/inverse_distance.c)
