#!/bin/bash
# An xsq-experiment sweep as a Slurm job array: array task I of N runs shard I/N of the job list
# and writes PARTS/part-I-of-N.xsqpart; a last job, started once every task has succeeded, merges
# the parts into RESULTS (the same bytes a single run would have written). docs/cluster.md says
# how to choose N and the CPUs, and how to resume after preemption.
#
#   ./slurm_array.sh submit 16                  # the experiment of ARGS below, 16 tasks
#   ./slurm_array.sh submit 16 --algorithms q,xsq --seeds 40 --steps 20000
#                                               # these options instead of ARGS
#   TASKS=3,7-8 ./slurm_array.sh submit 16      # only these tasks of the 16 (and the merge)
#
# submit prints the job ids and where the logs are. Every task runs with --resume: a task whose
# part is already in PARTS, intact, ends at once, so submitting the same sweep again after a
# preemption or a cancelled task runs only what is missing (`xsq-experiment status PARTS` lists
# it). By hand, without submit:
#
#   sbatch --array=1-16 slurm_array.sh [OPTIONS]
#   sbatch --dependency=afterok:<array job id> --cpus-per-task=1 slurm_array.sh merge
#
# Environment (read at submit and passed on to the jobs): XSQ_EXPERIMENT (the program, default
# xsq-experiment on PATH), PARTS (default parts), RESULTS (default results), LOGS (the folder of
# the logs, default logs), CPUS_PER_TASK (default 4: each task runs --threads CPUS_PER_TASK),
# TASKS (default 1-N), SHARDS (N, set by submit; by hand: the array's highest task id). Every
# task of a sweep must get the same options (merge refuses parts of different experiments).
#
#SBATCH --job-name=xsq-experiment
#SBATCH --cpus-per-task=4
#SBATCH --time=00:30:00
#SBATCH --output=xsq-experiment-%A_%a.log
set -euo pipefail

ARGS=(--paper --grid xsq.threshold.steps=5000,10000,20000)

XSQ_EXPERIMENT=${XSQ_EXPERIMENT:-xsq-experiment}
PARTS=${PARTS:-parts}
RESULTS=${RESULTS:-results}
LOGS=${LOGS:-logs}

case "${1:-}" in
  submit)
    n=${2:?usage: $0 submit N [OPTIONS...]}
    shift 2
    [[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "$0: submit N: '$n' is not a count" >&2; exit 2; }
    tasks=${TASKS:-1-$n}
    cpus=${CPUS_PER_TASK:-4}
    mkdir -p "$LOGS"
    logs=$(cd "$LOGS" && pwd)
    # The script's own path: sbatch copies it, so a job cannot find it again.
    array=$(SHARDS=$n sbatch --parsable --array="$tasks" --cpus-per-task="$cpus" \
      --output="$logs/xsq-experiment-%A_%a.log" "$0" "$@")
    array=${array%%;*}
    echo "submitted array job $array: tasks $tasks of $n, task I runs shard I/$n into $PARTS"
    # Cancelled by Slurm when a task fails or is cancelled (the dependency can no longer hold).
    merge=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes \
      --job-name=xsq-experiment-merge --cpus-per-task=1 \
      --output="$logs/xsq-experiment-merge-%j.log" "$0" merge)
    merge=${merge%%;*}
    echo "submitted merge job $merge: into $RESULTS once every task has succeeded"
    echo "logs: $logs/xsq-experiment-${array}_<task>.log (one per task) and" \
      "$logs/xsq-experiment-merge-$merge.log"
    echo "follow: tail -f $logs/xsq-experiment-${array}_*.log; squeue -j $array,$merge;" \
      "\"$XSQ_EXPERIMENT\" status $PARTS"
    exit 0
    ;;
  merge)
    echo "xsq-experiment: merging $PARTS into $RESULTS (job ${SLURM_JOB_ID:-?} on $(hostname))"
    exec "$XSQ_EXPERIMENT" merge --out "$RESULTS" "$PARTS"
    ;;
esac

: "${SLURM_ARRAY_TASK_ID:?run this script with sbatch --array=1-N (or: $0 submit N)}"
if (($# > 0)); then ARGS=("$@"); fi
n=${SHARDS:-${SLURM_ARRAY_TASK_MAX:?}}
echo "xsq-experiment: shard $SLURM_ARRAY_TASK_ID/$n into $PARTS (job" \
  "${SLURM_ARRAY_JOB_ID:-?}_$SLURM_ARRAY_TASK_ID on $(hostname), ${SLURM_CPUS_PER_TASK:-1} CPU(s))"
exec "$XSQ_EXPERIMENT" "${ARGS[@]}" --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --shard "$SLURM_ARRAY_TASK_ID/$n" --out "$PARTS" --resume
