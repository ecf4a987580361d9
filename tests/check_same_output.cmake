# Runs REFERENCE (the C example) and PROGRAM (the same example in another language) with ARGS and
# fails unless both exit 0 and print the same lines, compared bit for bit: the programs print each
# double as its IEEE-754 bits in hex followed by a readable decimal in parentheses, and only the
# decimals, which each language formats in its own way, are left out of the comparison. The
# reference must show a curve ("eval" lines), a "greedy" line and a "q" checksum line.
#   cmake -DREFERENCE=... -DPROGRAM=... [-DARGS="a;b"] -P check_same_output.cmake
function(run_program what result)
  execute_process(COMMAND ${what} ${ARGS} RESULT_VARIABLE rc
                  OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} ${ARGS} exited with ${rc}\n${out}\n${err}")
  endif()
  set(${result} "${out}" PARENT_SCOPE)
endfunction()

run_program(${REFERENCE} reference)
run_program(${PROGRAM} program)
string(REGEX REPLACE " \\([^)\n]*\\)" "" reference_bits "${reference}")
string(REGEX REPLACE " \\([^)\n]*\\)" "" program_bits "${program}")
string(REGEX MATCHALL "(^|\n)eval [0-9]+ [0-9a-f]+" points "${reference_bits}")
list(LENGTH points n)
if(n LESS 2 OR NOT reference_bits MATCHES "\ngreedy [0-9a-f]+\n" OR
   NOT reference_bits MATCHES "\nq [0-9]+ values, fnv1a64 [0-9a-f]+\n")
  message(FATAL_ERROR "${REFERENCE} printed no curve, greedy return or Q checksum:\n${reference}")
endif()
if(NOT reference_bits STREQUAL program_bits)
  message(FATAL_ERROR "${PROGRAM} differs from ${REFERENCE} for ${ARGS}.\n"
                      "--- ${REFERENCE}:\n${reference}--- ${PROGRAM}:\n${program}")
endif()
message(STATUS "${PROGRAM} equals ${REFERENCE} bit for bit (${n} curve points, greedy return, "
               "Q-table checksum)")
