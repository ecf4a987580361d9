#!/usr/bin/env bash
# The safety study (docs/study/safety.md): catastrophes during learning and steps to the level for
# Q-learning, XSQ-Learning and XSQ with the safe propagation rule (xsq.propagation.safe, both
# reaches: xsq.propagation.safe_reach = lowest, the default, and schedule) on every
# environment with catastrophes, 100 seeds (100-199) that no setting was chosen on. One runner
# output folder per environment and rule under OUT (default safety-study: LABEL-paper, LABEL-safe,
# LABEL-safe-schedule); then
# `python3 docs/study/make_safety.py OUT docs/study` writes the tables.
#   docs/study/run_safety.sh [OUT] [XSQ_EXPERIMENT]
# SEEDS (default 100-199) and STEPS_SCALE (default 1: the budgets below) shrink it for a smoke
# test, e.g. SEEDS=100-101 STEPS_SCALE=0.05.
set -euo pipefail
out=${1:-safety-study}
runner=${2:-xsq-experiment}
seeds=${SEEDS:-100-199}
scale=${STEPS_SCALE:-1}
mkdir -p "$out"
# label, environment, budget, evaluation interval, extra options (the control task's propagation
# settings are docs/study/run_control.sh's)
while read -r label env budget every extra; do
  steps=$(awk -v b="$budget" -v s="$scale" 'BEGIN { printf "%d", b * s }')
  every=$(awk -v e="$every" -v s="$scale" 'BEGIN { e = int(e * s); printf "%d", e < 1 ? 1 : e }')
  # shellcheck disable=SC2086
  set -- $extra
  "$runner" --env "$env" --algorithms q,xsq --seed-list "$seeds" --steps "$steps" \
    --eval-every "$every" --no-plot "$@" --out "$out/$label-paper"
  "$runner" --env "$env" --algorithms xsq --seed-list "$seeds" --steps "$steps" \
    --eval-every "$every" --no-plot "$@" --set xsq.propagation.safe=true --out "$out/$label-safe"
  "$runner" --env "$env" --algorithms xsq --seed-list "$seeds" --steps "$steps" \
    --eval-every "$every" --no-plot "$@" --set xsq.propagation.safe=true \
    --set xsq.propagation.safe_reach=schedule --out "$out/$label-safe-schedule"
done <<'PLAN'
cliffwalking cliffwalking 80000 500
frozenlake4 frozenlake:map=4x4 200000 2500
frozenlake8 frozenlake:map=8x8 500000 6250
grid3 grid:scenario=3 80000 500
cartpole cartpole:bins=6 1000000 25000 --set similarity=gaussian --set similarity.params=sigma_s=0.3333333333333333;sigma_a=0.1 --set xsq.threshold=linear --set xsq.delta=0.5 --set xsq.threshold.delta_end=1 --set xsq.threshold.steps=125000
PLAN
