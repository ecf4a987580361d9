# Similarity plugins: one folder each, one libxsq_<name>.so each (see plugins/README.md). Not abi/
# (the ABI header, added by the top-level CMakeLists.txt before the core) nor common/.
file(GLOB XSQ_PLUGIN_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${XSQ_PLUGIN_DIRS})
  get_filename_component(name ${dir} NAME)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt AND NOT name STREQUAL "abi")
    add_subdirectory(${dir})
  endif()
endforeach()
