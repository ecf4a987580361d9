# Fails when a Go source under DIR differs from gofmt's output, naming the files.
execute_process(COMMAND ${GOFMT} -l ${DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out
                ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "gofmt -l ${DIR} failed (${rc}): ${err}")
endif()
if(NOT out STREQUAL "")
  message(FATAL_ERROR "these files are not gofmt-formatted (run gofmt -w on them):\n${out}")
endif()
file(GLOB_RECURSE files ${DIR}/*.go)
list(LENGTH files n)
message(STATUS "${n} Go files are gofmt-formatted")
