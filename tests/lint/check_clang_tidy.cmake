# Runs clang-tidy (through run-clang-tidy, JOBS files at a time) with ROOT's .clang-tidy on every
# C and C++ source of ROOT's core/, capi/, plugins/ and apps/ in BUILD's compile_commands.json
# (and the headers of those folders they include), and fails listing the findings (.clang-tidy
# makes every warning an error).
# SOURCES: a regular expression for the sources to check instead (one file while fixing one).
if(NOT DEFINED SOURCES)
  set(SOURCES "^${ROOT}/(core|capi|plugins|apps)/.*\\.(c|cpp)$")
endif()
if(NOT EXISTS ${BUILD}/compile_commands.json)
  message(FATAL_ERROR "${BUILD}/compile_commands.json is missing: configure with "
                      "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON")
endif()
execute_process(
  COMMAND ${PYTHON} ${RUN_CLANG_TIDY} -clang-tidy-binary ${CLANG_TIDY} -p ${BUILD} -j ${JOBS}
          -quiet "-header-filter=^${ROOT}/(core|capi|plugins|apps)/"
          "${SOURCES}"
  WORKING_DIRECTORY ${ROOT} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
# run-clang-tidy asks clang-tidy for colours; the log is read without them.
string(ASCII 27 esc)
string(REGEX REPLACE "${esc}\\[[0-9;]*m" "" out "${out}")
string(REGEX REPLACE "${esc}\\[[0-9;]*m" "" err "${err}")
# It prints each clang-tidy command line (one per file), then what clang-tidy said.
string(REGEX MATCHALL "(^|\n)[^\n]*clang-tidy[^\n]* -p=[^\n]*" commands "${out}")
list(LENGTH commands n)
if(n EQUAL 0)
  message(FATAL_ERROR "run-clang-tidy checked no file (exit ${rc}):\n${out}\n${err}")
endif()
# One list item per finding (a ';' in a message would split it: read as ',').
string(REPLACE ";" "," flat "${out}")
string(REGEX MATCHALL "(^|\n)[^\n]*: (warning|error): [^\n]*" findings "${flat}")
list(LENGTH findings k)
if(NOT rc EQUAL 0 OR k GREATER 0)
  string(REPLACE ";" "" findings "${findings}")
  message(FATAL_ERROR "clang-tidy: ${k} findings in the ${n} files checked (fix them, or see "
                      "CONTRIBUTING.md on NOLINT):${findings}\n\nThe whole log:\n${out}\n${err}")
endif()
message(STATUS "clang-tidy: ${n} files checked, no finding")
