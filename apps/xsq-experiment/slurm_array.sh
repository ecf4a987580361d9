#!/bin/bash
# An xsq-experiment sweep as a Slurm job array: array task I of N runs shard I/N of the job list
# and writes PARTS/part-I-of-N.xsqpart; a last job, started once every task has succeeded, merges
# the parts into RESULTS (the same bytes a single run would have written).
#
#   ./slurm_array.sh submit 16        # submits the array (tasks 1..16) and the merge job
#
# or by hand:
#
#   sbatch --array=1-16 slurm_array.sh
#   sbatch --dependency=afterok:<array job id> --wrap "xsq-experiment merge --out results parts"
#
# Environment: XSQ_EXPERIMENT (the program, default xsq-experiment on PATH), PARTS (default
# parts), RESULTS (default results). Edit ARGS to choose the experiment; every task must get the
# same ARGS (merge refuses parts of different experiments).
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

if [[ "${1:-}" == "submit" ]]; then
  n=${2:?usage: $0 submit N}
  array=$(sbatch --parsable --array="1-$n" "$0")
  sbatch --parsable --dependency="afterok:${array%%;*}" --job-name=xsq-experiment-merge \
    --output=xsq-experiment-merge-%j.log \
    --wrap "\"$XSQ_EXPERIMENT\" merge --out \"$RESULTS\" \"$PARTS\""
  exit 0
fi

: "${SLURM_ARRAY_TASK_ID:?run this script with sbatch --array=1-N (or: $0 submit N)}"
# Tasks are numbered 1..N; N is the array's highest task id.
n=${SLURM_ARRAY_TASK_MAX:-${SLURM_ARRAY_TASK_COUNT:?}}
exec "$XSQ_EXPERIMENT" "${ARGS[@]}" --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --shard "$SLURM_ARRAY_TASK_ID/$n" --out "$PARTS"
