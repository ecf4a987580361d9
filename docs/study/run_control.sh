#!/usr/bin/env bash
# The classic-control study (docs/study/control.md): every task at three resolutions, Q-learning,
# SARSA and Expected SARSA with and without XSQ's propagation, 100 seeds (100-199) that no setting
# was chosen on. One runner output folder per task and resolution under OUT (default
# control-study); then `python3 docs/study/make_control.py OUT docs/study` writes the tables and
# the figure.
#   docs/study/run_control.sh [OUT] [XSQ_EXPERIMENT]
set -euo pipefail
out=${1:-control-study}
runner=${2:-xsq-experiment}
algorithms=q,xsq,sarsa,xsq_sarsa,expected_sarsa,xsq_expected_sarsa
mkdir -p "$out"
# task bins budget: the budgets are compute-bound (docs/study/control.md, "Budgets")
while read -r task bins budget; do
  every=$((budget / 40))
  # Propagation: a Gaussian over the normalised bin centres with sigma_s = 2 bins (2 / bins in
  # feature units) and sigma_a = 0.1 (no propagation across actions), the threshold going
  # linearly from 0.5 to 1 over the first eighth of the budget (the paper's 10,000 of 80,000).
  sigma=$(awk -v b="$bins" 'BEGIN { printf "%.17g", 2 / b }')
  "$runner" --env "$task:bins=$bins" --algorithms "$algorithms" --seed-list 100-199 \
    --steps "$budget" --eval-every "$every" --eval-episodes 21 --no-plot \
    --set similarity=gaussian --set "similarity.params=sigma_s=$sigma;sigma_a=0.1" \
    --set xsq.threshold=linear --set xsq.delta=0.5 --set xsq.threshold.delta_end=1 \
    --set xsq.threshold.steps=$((budget / 8)) \
    --out "$out/$task-$bins"
done <<'PLAN'
mountaincar 10 1000000
pendulum 10 1000000
cartpole 6 1000000
acrobot 6 500000
mountaincar 30 2000000
pendulum 30 2000000
cartpole 10 2000000
acrobot 10 500000
mountaincar 100 5000000
pendulum 100 5000000
cartpole 20 3000000
acrobot 20 500000
PLAN
