# The shipped similarity plugin libxsq_jaccard.so (see jaccard.c for its definition and parameters).
include(${PROJECT_SOURCE_DIR}/plugins/common/XsqPlugin.cmake)
xsq_add_plugin(NAME jaccard SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/jaccard.c)
