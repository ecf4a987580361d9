#!/bin/bash
# An xsq.tune study as a Slurm job array: array tasks 1..N are workers (`python3 -m xsq.tune
# OPTIONS --storage STORAGE --worker`) that share one Optuna journal file and run its trials until
# the study holds --trials of them; a last job, started once every task has ended (afterany: also
# when one failed, was cancelled or hit its time limit), runs the same command without --worker.
# That run completes any trial the workers left (a killed worker's trial runs again), validates
# the best configurations on the held-out seeds and writes the report into OUT, as a run on one
# machine would. docs/cluster.md ("Tuning on a cluster") says how many workers to choose and what
# is deterministic.
#
#   ./tune_array.sh submit 8 --param xsq.delta=0.5:0.95 --param xsq.threshold=linear,visits \
#       --seeds 0-49 --heldout-seeds 100-199 --trials 40
#   TASKS=3 ./tune_array.sh submit 8 ...        # one more worker for the same study (task 3)
#
# OPTIONS are xsq.tune's (python3 -m xsq.tune --help) except --storage, --worker, --threads and
# --out, which the script gives. submit prints the job ids and where the logs are. Submitting the
# same study again (same STORAGE, same OPTIONS) resumes it: the workers run only the missing
# trials. By hand, without submit:
#
#   STORAGE=journal:$PWD/study.journal sbatch --array=1-8 tune_array.sh worker OPTIONS
#   STORAGE=journal:$PWD/study.journal sbatch --dependency=afterany:<array job id> \
#       tune_array.sh report OPTIONS
#
# Environment (read at submit and passed on to the jobs): XSQ_PYTHON (the interpreter with xsq and
# Optuna, default python3 on PATH), STORAGE (default journal:study.journal, on a file system every
# node sees; made absolute at submit), OUT (the report's folder, default tuning), LOGS (the folder
# of the logs, default logs), CPUS_PER_TASK (default 4: each worker runs --threads CPUS_PER_TASK),
# TASKS (default 1-N).
#
#SBATCH --job-name=xsq-tune
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --output=xsq-tune-%A_%a.log
set -euo pipefail

XSQ_PYTHON=${XSQ_PYTHON:-python3}
STORAGE=${STORAGE:-journal:study.journal}
OUT=${OUT:-tuning}
LOGS=${LOGS:-logs}

case "${1:-}" in
  submit)
    n=${2:?usage: $0 submit N OPTIONS...}
    shift 2
    [[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "$0: submit N: '$n' is not a count" >&2; exit 2; }
    (($# > 0)) || { echo "$0: submit N OPTIONS: give xsq.tune's options (--param ...)" >&2; exit 2; }
    for a in "$@"; do
      case "$a" in
        --storage | --storage=* | --worker | --out | --out=* | --threads | --threads=*)
          echo "$0: $a: the script sets it (STORAGE, OUT, CPUS_PER_TASK)" >&2
          exit 2
          ;;
      esac
    done
    case "$STORAGE" in
      journal:*) storage=journal:$(readlink -m "${STORAGE#journal:}") ;;
      *) storage=$STORAGE ;; # an SQLite file or a server's URL: the workers' business
    esac
    out=$(readlink -m "$OUT")
    tasks=${TASKS:-1-$n}
    cpus=${CPUS_PER_TASK:-4}
    mkdir -p "$LOGS"
    logs=$(cd "$LOGS" && pwd)
    # The script's own path: sbatch copies it, so a job cannot find it again.
    array=$(STORAGE=$storage OUT=$out sbatch --parsable --array="$tasks" --cpus-per-task="$cpus" \
      --output="$logs/xsq-tune-%A_%a.log" "$0" worker "$@")
    array=${array%%;*}
    echo "submitted array job $array: tasks $tasks of $n, each a worker of the study in $storage"
    report=$(STORAGE=$storage OUT=$out sbatch --parsable --dependency="afterany:$array" \
      --job-name=xsq-tune-report --cpus-per-task="$cpus" \
      --output="$logs/xsq-tune-report-%j.log" "$0" report "$@")
    report=${report%%;*}
    echo "submitted report job $report: validation and report into $out once every task has ended"
    echo "logs: $logs/xsq-tune-${array}_<task>.log (one per worker) and" \
      "$logs/xsq-tune-report-$report.log"
    echo "follow: tail -f $logs/xsq-tune-${array}_*.log; squeue -j $array,$report"
    exit 0
    ;;
  worker | report)
    mode=$1
    shift
    threads=${SLURM_CPUS_PER_TASK:-1}
    if [[ "$mode" == worker ]]; then
      echo "xsq.tune: worker ${SLURM_ARRAY_TASK_ID:-?} of $STORAGE (job" \
        "${SLURM_ARRAY_JOB_ID:-${SLURM_JOB_ID:-?}}_${SLURM_ARRAY_TASK_ID:-?} on $(hostname)," \
        "$threads CPU(s))"
      exec "$XSQ_PYTHON" -m xsq.tune "$@" --storage "$STORAGE" --threads "$threads" --worker
    fi
    echo "xsq.tune: report of $STORAGE into $OUT (job ${SLURM_JOB_ID:-?} on $(hostname)," \
      "$threads CPU(s))"
    exec "$XSQ_PYTHON" -m xsq.tune "$@" --storage "$STORAGE" --threads "$threads" --out "$OUT"
    ;;
  *)
    echo "usage: $0 submit N OPTIONS... (or, under sbatch: $0 worker|report OPTIONS...)" >&2
    exit 2
    ;;
esac
