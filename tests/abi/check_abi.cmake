# The ABI checks of tests/abi (see its CMakeLists.txt). MODE:
#   check     abidw BINARY (public types from HEADERS, '|'-separated folders) into CURRENT, then
#             abidiff BASELINE CURRENT; added functions and variables are allowed, any other
#             reported change fails with abidiff's report
#   baseline  abidw BINARY into BASELINE
#   symbols   the function and variable symbols of BASELINE equal the names of EXPECTED
cmake_minimum_required(VERSION 3.24)

function(run_abidw out)
  string(REPLACE "|" ";" dirs "${HEADERS}")
  set(args)
  foreach(d ${dirs})
    list(APPEND args --headers-dir ${d})
  endforeach()
  # Only the exported interfaces and the types of the public headers; no paths of the machine
  # that wrote it (the C ABI's debug information names its sources relative to the project).
  execute_process(COMMAND ${ABIDW} ${args} --no-corpus-path --no-show-locs --no-comp-dir-path
                          --drop-private-types --exported-interfaces-only
                          --out-file ${out} ${BINARY}
                  RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "abidw ${BINARY} failed (${rc}): ${err}")
  endif()
endfunction()

if(MODE STREQUAL "baseline")
  run_abidw(${BASELINE})
  message(STATUS "wrote ${BASELINE}")
elseif(MODE STREQUAL "check")
  if(NOT EXISTS ${BASELINE})
    message(FATAL_ERROR "no ABI baseline ${BASELINE}: write it with the xsq_abi_baseline target")
  endif()
  run_abidw(${CURRENT})
  file(STRINGS ${CURRENT} types REGEX "<(class-decl|typedef-decl|enum-decl) ")
  list(LENGTH types ntypes)
  if(ntypes EQUAL 0)
    message(FATAL_ERROR "abidw found no types in ${BINARY}: it was built without debug "
                        "information, so abidiff could compare symbol names only")
  endif()
  execute_process(COMMAND ${ABIDIFF} --no-added-syms --suppressions ${SUPPRESSIONS}
                          ${BASELINE} ${CURRENT}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE report ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    # abidiff's status is a bit mask: 1 error, 2 usage error, 4 ABI change, 8 incompatible change
    message(FATAL_ERROR "the ABI of ${BINARY} differs from the baseline ${BASELINE} "
                        "(abidiff status ${rc}; only additions are allowed within ABI 1, "
                        "docs/compatibility.md):\n${report}${err}")
  endif()
  message(STATUS "the ABI of ${BINARY} (${ntypes} types) keeps the baseline ${BASELINE}")
elseif(MODE STREQUAL "symbols")
  file(STRINGS ${BASELINE} lines REGEX "<elf-symbol name='[^']+'")
  set(names)
  foreach(l ${lines})
    string(REGEX MATCH "<elf-symbol name='([^']+)'" _ "${l}")
    list(APPEND names ${CMAKE_MATCH_1})
  endforeach()
  list(REMOVE_DUPLICATES names)
  list(SORT names)
  file(STRINGS ${EXPECTED} expected)
  list(SORT expected)
  # Within ABI 1 symbols are only added: every symbol of the baseline is still in the list; the
  # list may hold more (the additions since the baseline's release, which abi.library lets pass).
  set(extra ${names})
  list(REMOVE_ITEM extra ${expected})
  if(extra)
    message(FATAL_ERROR "the symbols of the ABI baseline ${BASELINE} are not all in ${EXPECTED}\n"
                        "  in the baseline only (removed): ${extra}")
  endif()
  set(added ${expected})
  list(REMOVE_ITEM added ${names})
  list(LENGTH names n)
  list(LENGTH added k)
  message(STATUS "the ${n} symbols of ${BASELINE} are in ${EXPECTED}, which adds ${k}: ${added}")
else()
  message(FATAL_ERROR "check_abi.cmake: unknown MODE '${MODE}'")
endif()
