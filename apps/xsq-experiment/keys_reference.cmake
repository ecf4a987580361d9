# cmake -DPROGRAM=xsq-experiment -DOUT=keys.md -P keys_reference.cmake: writes the keys reference
# of the program's build (xsq-experiment --keys-reference) to OUT, failing on any error.
execute_process(COMMAND ${PROGRAM} --keys-reference OUTPUT_FILE ${OUT}.tmp RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  file(REMOVE ${OUT}.tmp)
  message(FATAL_ERROR "${PROGRAM} --keys-reference failed: ${rc}")
endif()
file(RENAME ${OUT}.tmp ${OUT})
