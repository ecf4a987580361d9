# Compiles one source file (syntax only) and checks the outcome: EXPECT=fail needs the compiler
# to fail with output matching every regular expression of REGEX, EXPECT=ok needs it to succeed.
# COMPILER, SOURCE, FLAGS as given by tests/capi/CMakeLists.txt; FLAGS and REGEX are lists
# separated by '|' (a ';' would not survive add_test).
string(REPLACE "|" ";" FLAGS "${FLAGS}")
string(REPLACE "|" ";" REGEX "${REGEX}")
execute_process(COMMAND ${COMPILER} ${FLAGS} -fsyntax-only ${SOURCE}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(text "${out}${err}")
if(EXPECT STREQUAL "ok")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${SOURCE} does not compile (${rc}):\n${text}")
  endif()
elseif(EXPECT STREQUAL "fail")
  if(rc EQUAL 0)
    message(FATAL_ERROR "${SOURCE} compiled, but it must not")
  endif()
  foreach(re ${REGEX})
    if(NOT text MATCHES "${re}")
      message(FATAL_ERROR "${SOURCE} failed to compile, but its output does not match '${re}':\n"
                          "${text}")
    endif()
  endforeach()
else()
  message(FATAL_ERROR "EXPECT must be ok or fail, not '${EXPECT}'")
endif()
message(STATUS "${SOURCE}: ${EXPECT} as expected")
