# The lint checks (label lint; CONTRIBUTING.md says how to run each by hand). Each is reported as
# skipped, naming the Debian package to install, where its tool is missing. The Rust ones
# (rustfmt, clippy) are in bindings/rust/CMakeLists.txt and go vet in bindings/go/CMakeLists.txt,
# where the bindings' toolchain settings are.

# clang-tidy with the repository's .clang-tidy over the C and C++ sources of the library, its
# plugins and its tools (core/, capi/, plugins/, apps/; not the tests, examples or benchmarks),
# compiled as this build compiles them (compile_commands.json), every warning an error.
find_program(XSQ_CLANG_TIDY NAMES clang-tidy-14 clang-tidy)
find_program(XSQ_RUN_CLANG_TIDY NAMES run-clang-tidy-14 run-clang-tidy)
if(NOT CMAKE_EXPORT_COMPILE_COMMANDS)
  add_test(NAME lint.clang_tidy COMMAND ${CMAKE_COMMAND} -E echo
           "lint.clang_tidy skipped: configure with -DCMAKE_EXPORT_COMPILE_COMMANDS=ON")
elseif(XSQ_CLANG_TIDY AND XSQ_RUN_CLANG_TIDY)
  add_test(NAME lint.clang_tidy
    COMMAND ${CMAKE_COMMAND} -DPYTHON=${XSQ_PYTHON} -DRUN_CLANG_TIDY=${XSQ_RUN_CLANG_TIDY}
            -DCLANG_TIDY=${XSQ_CLANG_TIDY} -DBUILD=${CMAKE_BINARY_DIR} -DROOT=${PROJECT_SOURCE_DIR}
            -DJOBS=2 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_clang_tidy.cmake)
  # Two clang-tidy processes at a time: it takes both of CI's cores.
  set_tests_properties(lint.clang_tidy PROPERTIES PROCESSORS 2 TIMEOUT 900)
else()
  add_test(NAME lint.clang_tidy COMMAND ${CMAKE_COMMAND} -E echo
           "lint.clang_tidy skipped: clang-tidy is not installed (apt-get install clang-tidy)")
endif()
set_tests_properties(lint.clang_tidy PROPERTIES LABELS lint
  SKIP_REGULAR_EXPRESSION "lint.clang_tidy skipped")

# flake8 (Debian's python3-flake8, for /usr/bin/python3) with the repository's .flake8 over the
# Python package and its setup.py, the runner's plot script, the examples and the Python tests.
# Not docs/study or docs/tuning: those are the scripts that made the studies' figures.
if(XSQ_PYTHON)
  execute_process(COMMAND ${XSQ_PYTHON} -m flake8 --version RESULT_VARIABLE xsq_no_flake8
                  OUTPUT_QUIET ERROR_QUIET)
endif()
if(XSQ_PYTHON AND NOT xsq_no_flake8)
  add_test(NAME lint.flake8
    COMMAND ${XSQ_PYTHON} -m flake8 --config ${PROJECT_SOURCE_DIR}/.flake8
            bindings/python apps examples tests
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
else()
  add_test(NAME lint.flake8 COMMAND ${CMAKE_COMMAND} -E echo
           "lint.flake8 skipped: flake8 is not installed for /usr/bin/python3 (apt-get install flake8)")
endif()
set_tests_properties(lint.flake8 PROPERTIES LABELS lint SKIP_REGULAR_EXPRESSION "lint.flake8 skipped")

# Commit subjects of at most 72 characters, on every commit since v1.0.0 (CONTRIBUTING.md).
# Skipped outside a git checkout, without git, or where the tag is missing (a shallow clone).
add_test(NAME lint.commit_subjects
  COMMAND ${XSQ_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_commit_subjects.py ${PROJECT_SOURCE_DIR}
          v1.0.0)
set_tests_properties(lint.commit_subjects PROPERTIES LABELS lint SKIP_RETURN_CODE 77)
