# The Python binding's pytest suite, with Debian's interpreter (which has python3-pytest).
if(XSQ_PYTHON)
  execute_process(COMMAND ${XSQ_PYTHON} -c "import pytest" RESULT_VARIABLE xsq_no_pytest
                  OUTPUT_QUIET ERROR_QUIET)
endif()
if(NOT XSQ_PYTHON OR xsq_no_pytest)
  message(FATAL_ERROR "The Python binding tests need pytest for /usr/bin/python3.\n"
                      "Install it with:  apt-get install python3-pytest")
endif()
add_test(NAME python.binding
  COMMAND ${XSQ_PYTHON} -m pytest -q -p no:cacheprovider
          --ignore=${CMAKE_CURRENT_SOURCE_DIR}/test_tune.py
          --ignore=${CMAKE_CURRENT_SOURCE_DIR}/test_tune_workers.py
          --ignore=${CMAKE_CURRENT_SOURCE_DIR}/test_wrappers.py ${CMAKE_CURRENT_SOURCE_DIR})
# xsq.wrappers (Discretize), with its cross-check against the built-in mountaincar.
add_test(NAME python.wrappers
  COMMAND ${XSQ_PYTHON} -m pytest -q -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/test_wrappers.py)
# xsq.tune (Optuna): its own test, reported as skipped, with the reason, when python3-optuna is
# missing (apt-get install python3-optuna).
add_test(NAME python.tune
  COMMAND ${XSQ_PYTHON} -m pytest -q -rs -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/test_tune.py)
# xsq.tune on a cluster: the journal storage and --worker (three concurrent worker processes on
# one study, a worker killed with kill -9 mid-trial and recovered, the locks); skipped as above.
add_test(NAME python.tune_workers
  COMMAND ${XSQ_PYTHON} -m pytest -q -rs -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/test_tune_workers.py)
# xsq.gym against the stand-in Gymnasium of tests/python/gymnasium_standin (CI has no Gymnasium;
# docs/python.md gives the by-hand run against the real one). python.binding runs the same file
# without it (the adapter over its own base class).
add_test(NAME python.gym
  COMMAND ${XSQ_PYTHON} -m pytest -q -rs -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/test_gym.py)
set(xsq_python_env "PYTHONPATH=${PROJECT_SOURCE_DIR}/bindings/python" "XSQ_LIBRARY=$<TARGET_FILE:xsq>"
    "XSQ_INCLUDE_DIR=${PROJECT_SOURCE_DIR}/capi/include"
    "XSQ_TEST_FIXTURE_DIR=${CMAKE_BINARY_DIR}/tests/plugins/fixtures")
list(APPEND xsq_python_env ${XSQ_PYTHON_SANITIZER_ENV})
set_tests_properties(python.binding python.wrappers PROPERTIES LABELS python
  ENVIRONMENT "${xsq_python_env}")
set(xsq_python_gym_env ${xsq_python_env})
list(REMOVE_AT xsq_python_gym_env 0)
set(xsq_standin ${CMAKE_CURRENT_SOURCE_DIR}/gymnasium_standin)
list(INSERT xsq_python_gym_env 0 "PYTHONPATH=${xsq_standin}:${PROJECT_SOURCE_DIR}/bindings/python"
     "XSQ_TEST_GYMNASIUM_STANDIN=1")
set_tests_properties(python.gym PROPERTIES LABELS python ENVIRONMENT "${xsq_python_gym_env}")
set_tests_properties(python.tune python.tune_workers PROPERTIES LABELS python
  ENVIRONMENT "${xsq_python_env}"
  SKIP_REGULAR_EXPRESSION "optuna is not installed")

# docs/python.md's pip install on a fresh copy of the source tree (git ls-files, committed in a new
# repository): /usr/bin/python3 -m venv --system-site-packages, pip install --no-build-isolation
# ./bindings/python (setup.py builds libxsq, its plugins and the probe with CMake, reusing nothing
# of this build), then training from / with no XSQ_* variable; the copy's git status must stay
# empty. The library is its own, never sanitized (no sanitizer environment). Skipped, with the
# reason, when venv, pip or git is missing (apt-get install python3-venv python3-pip git). A CMake
# build of the library at -j2 takes minutes, hence the timeout.
add_test(NAME python.pip_install
  COMMAND ${XSQ_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_pip_install.py
          ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/pip_install)
set_tests_properties(python.pip_install PROPERTIES LABELS "python;install;packaging"
  SKIP_RETURN_CODE 77 TIMEOUT 1800)
