add_subdirectory(core)
add_subdirectory(capi)
# Optional suites, each owning its folder: plugins (fixture plugins, install test), runner
# (xsq-experiment end to end), python (the ctypes binding).
foreach(suite plugins runner python)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/CMakeLists.txt)
    add_subdirectory(${suite})
  endif()
endforeach()
