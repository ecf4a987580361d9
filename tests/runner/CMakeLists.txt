# End-to-end tests of the experiment runner xsq-experiment (apps/xsq-experiment), through ctest:
# files and summary.json schema of a small run, --threads determinism, --shard + merge equal to a
# single run, bad arguments (exit 2, no output), a run without matplotlib, and a run on frozenlake (its
# finite-horizon optimum, failed runs, layout and maps.png) and --env-file (the same runs as the
# built-in frozenlake from its MDP file; bad files refused), the integrity of the part files (600
# mutations of a real part and crafted parts: none accepted), the read limits (/dev/zero, FIFOs,
# files over their cap), the replacement of --out (roots and foreign folders refused, stale
# staging folders removed), write errors (a file size limit, ENOSPC on a small tmpfs when one can
# be mounted: no temporary file left), a part path that is a FIFO, a symbolic link or a folder
# (refused, not replaced), I/O torture (XSQ_FAULT_INJECT=n fails the n-th write, fsync, rename,
# ... of a part and of the outputs' commit, for every n: a clear error, nothing lost or left),
# 60 kill -9 around the final move (never mixed), and
# the memory of a large environment's agents in the progress output, --resume with `status` (intact parts kept, damaged ones run again, the printed commands complete
# a sweep), --level (its forms in summary.json and tables.md, through parts and merge), and the
# format fixtures of tests/fixtures/formats (an old part merges to its runs, an old summary.json
# is still this tool's). The checks need only the Python standard library.
if(NOT TARGET xsq-experiment)
  message(STATUS "XSQ_BUILD_APPS is OFF: the xsq-experiment tests (tests/runner) are not added")
  return()
endif()
if(EXISTS /usr/bin/python3)
  set(XSQ_RUNNER_TEST_PYTHON /usr/bin/python3)
else()
  find_program(XSQ_RUNNER_TEST_PYTHON NAMES python3)
endif()
if(NOT XSQ_RUNNER_TEST_PYTHON)
  message(STATUS "python3 not found: the xsq-experiment tests (tests/runner) are not added")
  return()
endif()

foreach(check end_to_end threads shard_merge bad_arguments no_matplotlib other_env env_file
              part_integrity read_limits out_folder write_errors write_kinds io_torture kill_commit
              td_algorithms resume_status two_envs control level formats characterise
              memory lsh_threads)
  add_test(NAME runner.${check}
    COMMAND ${XSQ_RUNNER_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_runner.py ${check}
            $<TARGET_FILE:xsq-experiment> ${CMAKE_CURRENT_BINARY_DIR}/work/${check})
  set_tests_properties(runner.${check} PROPERTIES LABELS runner TIMEOUT 120)
endforeach()
set_tests_properties(runner.part_integrity runner.kill_commit PROPERTIES TIMEOUT 300)
# --version: this project's version.
string(REPLACE "." "\\." xsq_version_re "${PROJECT_VERSION}")
add_test(NAME runner.version COMMAND xsq-experiment --version)
set_tests_properties(runner.version PROPERTIES LABELS runner
  PASS_REGULAR_EXPRESSION "^xsq-experiment ${xsq_version_re} ")
# The runner's thread pool: --threads determinism and shard + merge (.ci/sanitize tsan).
set_property(TEST runner.threads runner.shard_merge APPEND PROPERTY LABELS concurrency)

# A sweep as a Slurm job array on a real single-node Slurm started by the test (munged, slurmctld
# and slurmd in a temporary folder, on free ports), through the shipped slurm_array.sh: the merged
# outputs equal a local run's byte for byte, also after a task cancelled with scancel is completed
# by submitting the sweep again (--resume). Skipped (exit 77) when Slurm or MUNGE is not installed
# (apt-get install slurm-wlm munge). Its 3 array tasks run side by side on 2 CPUs: PROCESSORS 2.
# Not run by .ci/sanitize (label slurm): the runner's code it drives is the resume_status test's.
find_program(XSQ_BASH NAMES bash)
if(XSQ_BASH)
  add_test(NAME runner.slurm
    COMMAND ${XSQ_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/check_slurm.sh
            $<TARGET_FILE:xsq-experiment> ${PROJECT_SOURCE_DIR}/apps/xsq-experiment/slurm_array.sh
            ${CMAKE_CURRENT_BINARY_DIR}/work/slurm)
  set_tests_properties(runner.slurm PROPERTIES LABELS slurm TIMEOUT 240 SKIP_RETURN_CODE 77
                       PROCESSORS 2)
  # An xsq.tune study as a job array of workers on one journal and its report job, through the
  # shipped tune_array.sh, on the same kind of cluster (check_slurm_tune.sh): exactly --trials
  # trials, each value reproduced alone, the report of a one-process run's form; a worker
  # cancelled with scancel mid-study, the study completed by the report job. Skipped (exit 77)
  # without Slurm, MUNGE or Optuna.
  if(TARGET xsq)
    add_test(NAME runner.slurm_tune
      COMMAND ${XSQ_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/check_slurm.sh ${XSQ_RUNNER_TEST_PYTHON}
              ${PROJECT_SOURCE_DIR}/apps/xsq-experiment/tune_array.sh
              ${CMAKE_CURRENT_BINARY_DIR}/work/slurm_tune tune)
    set_tests_properties(runner.slurm_tune PROPERTIES LABELS slurm TIMEOUT 240
      SKIP_RETURN_CODE 77 PROCESSORS 2
      ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/bindings/python;XSQ_LIBRARY=$<TARGET_FILE:xsq>")
  endif()
endif()
