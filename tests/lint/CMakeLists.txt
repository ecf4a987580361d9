# The lint checks (label lint; CONTRIBUTING.md says how to run each by hand). Each is reported as
# skipped, naming the Debian package to install, where its tool is missing. The Rust ones
# (rustfmt, clippy) are in bindings/rust/CMakeLists.txt and go vet in bindings/go/CMakeLists.txt,
# where the bindings' toolchain settings are.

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
