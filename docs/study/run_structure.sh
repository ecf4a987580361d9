#!/usr/bin/env bash
# The structure study (docs/study/structure.md): each environment's similarity structure
# (xsq-experiment --characterise) and XSQ's gain over Q-learning on it (q and xsq, 100 seeds,
# 100-199), for the paper's grid scenarios, cliffwalking, both frozenlakes, taxi and the MDP files
# of docs/study/gen_structured_mdp.py (copies of states with noise of a chosen size). One folder
# per environment under OUT (default structure-study), each with the runner's outputs and
# characterise.md; then `python3 docs/study/make_structure.py OUT docs/study`.
#   docs/study/run_structure.sh [OUT] [XSQ_EXPERIMENT]
# SEEDS (default 100-199) and STEPS_SCALE (default 1) shrink it for a smoke test.
set -euo pipefail
out=${1:-structure-study}
runner=${2:-xsq-experiment}
seeds=${SEEDS:-100-199}
scale=${STEPS_SCALE:-1}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out/mdps"
python3 "$here/gen_structured_mdp.py" "$out/mdps" 1
plan=$(cat <<'PLAN'
grid1 --env grid:scenario=1 80000 500
grid2 --env grid:scenario=2 80000 500
grid3 --env grid:scenario=3 80000 500
cliffwalking --env cliffwalking 80000 500
frozenlake4 --env frozenlake:map=4x4 200000 2500
frozenlake8 --env frozenlake:map=8x8 500000 6250
taxi --env taxi 400000 5000
PLAN
)
for f in "$out"/mdps/*.mdp; do
  plan+=$'\n'"$(basename "$f" .mdp) --env-file $f 10000 50"
done
while read -r label opt env budget every; do
  steps=$(awk -v b="$budget" -v s="$scale" 'BEGIN { printf "%d", b * s }')
  every=$(awk -v e="$every" -v s="$scale" 'BEGIN { e = int(e * s); printf "%d", e < 1 ? 1 : e }')
  rm -rf "$out/$label"
  "$runner" "$opt" "$env" --algorithms q,xsq --seed-list "$seeds" --steps "$steps" \
    --eval-every "$every" --no-plot --out "$out/$label"
  "$runner" --characterise "$opt" "$env" > "$out/$label/characterise.md"
done <<<"$plan"
