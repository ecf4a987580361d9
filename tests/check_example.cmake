# Runs an example and checks what it must show: exit status 0, a "greedy return R" line with R
# within TOLERANCE of the documented OPTIMUM, and, when the program prints "optimal return V",
# V equal to OPTIMUM (the value-iteration figure the docs give).
#   cmake -DPROGRAM=... [-DARGS="a;b"] -DOPTIMUM=95 -DTOLERANCE=1 -P check_example.cmake
execute_process(COMMAND ${PROGRAM} ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out
                ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${PROGRAM} exited with ${rc}\n${out}\n${err}")
endif()
if(NOT out MATCHES "greedy return (-?[0-9]+\\.[0-9]+)")
  message(FATAL_ERROR "${PROGRAM} printed no 'greedy return':\n${out}\n${err}")
endif()
set(greedy ${CMAKE_MATCH_1})
math(EXPR floor_whole "${OPTIMUM} - ${TOLERANCE}")
if(greedy LESS floor_whole)
  message(FATAL_ERROR "${PROGRAM}: greedy return ${greedy} is more than ${TOLERANCE} below the "
                      "optimum ${OPTIMUM}\n${out}")
endif()
if(greedy GREATER OPTIMUM)
  message(FATAL_ERROR "${PROGRAM}: greedy return ${greedy} is above the optimum ${OPTIMUM}")
endif()
if(out MATCHES "optimal return (-?[0-9]+\\.[0-9]+)")
  if(NOT CMAKE_MATCH_1 EQUAL OPTIMUM)
    message(FATAL_ERROR "${PROGRAM}: optimal return ${CMAKE_MATCH_1}, documented ${OPTIMUM}")
  endif()
endif()
message(STATUS "${PROGRAM}: exit 0, greedy return ${greedy} (optimum ${OPTIMUM})")
