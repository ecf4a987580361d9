add_subdirectory(core)
add_subdirectory(capi)
# Optional suites, each owning its folder: plugins (fixture plugins, install test), runner
# (xsq-experiment end to end), python (the ctypes binding), fuzz (the parsers' fuzz targets).
foreach(suite plugins runner python fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/CMakeLists.txt)
    add_subdirectory(${suite})
  endif()
endforeach()

# The sources are formatted with the repository's .clang-format (when clang-format is installed).
find_program(XSQ_CLANG_FORMAT NAMES clang-format clang-format-14)
if(XSQ_CLANG_FORMAT)
  add_test(NAME format.clang_format
    COMMAND ${CMAKE_COMMAND} -DCLANG_FORMAT=${XSQ_CLANG_FORMAT} -DROOT=${PROJECT_SOURCE_DIR}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_format.cmake)
  set_tests_properties(format.clang_format PROPERTIES LABELS format)
endif()
