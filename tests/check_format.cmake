# Fails when a C or C++ source under the project's folders differs from clang-format's output.
set(files)
foreach(dir capi core plugins bindings tests examples)
  file(GLOB_RECURSE found ${ROOT}/${dir}/*.c ${ROOT}/${dir}/*.h ${ROOT}/${dir}/*.cpp
       ${ROOT}/${dir}/*.hpp)
  list(APPEND files ${found})
endforeach()
execute_process(COMMAND ${CLANG_FORMAT} --dry-run -Werror ${files}
                WORKING_DIRECTORY ${ROOT} RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "these files are not clang-formatted (run clang-format -i on them):\n${err}")
endif()
list(LENGTH files n)
message(STATUS "${n} files are clang-formatted")
