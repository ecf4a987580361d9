# An xsq.tune study as a Slurm job array (sourced by check_slurm.sh ... tune once its cluster is
# up; RUNNER is the Python interpreter, SCRIPT the shipped tune_array.sh; PYTHONPATH and
# XSQ_LIBRARY come from ctest):
#   1. a study of 8 trials as 3 workers and the report job: exactly 8 trials, numbered 0-7, all
#      finished; the workers' "ran K" add up to 8; every trial's value is what its configuration
#      gives when run again alone (bit for bit); the report has the form of a one-process run's;
#   2. a study of 12 trials as 2 workers, one cancelled with scancel while it runs trials: the
#      report job (afterany) still runs, completes the study to exactly 12 finished trials (a
#      trial the SIGTERM cut is failed and its configuration run again; one cut before all its
#      parameters were suggested had none, and is only counted) and writes the report.
# shellcheck shell=bash

[[ -n "${PYTHONPATH:-}" && -n "${XSQ_LIBRARY:-}" ]] ||
  fail "PYTHONPATH and XSQ_LIBRARY must point at bindings/python and libxsq (ctest sets them)"
# Tiny: scenario 1, 3000 steps, 6 seeds; the report validates on 4 held-out seeds.
TUNE=(--param xsq.delta=0.6:0.95 --param xsq.threshold=linear,visits --env scenario:1
  --seeds 0-5 --heldout-seeds 100-103 --steps 3000 --eval-episodes 3 --startup-trials 3
  --heartbeat 2)

tune_submit() { # DIR TASKS OPTIONS...: the study in DIR; sets ARRAY and REPORT
  local dir=$1 n=$2 out
  shift 2
  out=$(cd "$dir" && XSQ_PYTHON=$RUNNER STORAGE=journal:$dir/study.journal OUT=$dir/tuning \
    LOGS=$dir/logs CPUS_PER_TASK=1 "$SCRIPT" submit "$n" "$@" 2>&1) ||
    fail "$SCRIPT submit $n $* failed: $out"
  echo "$out" | sed 's/^/  submit: /'
  ARRAY=$(echo "$out" | sed -n 's/^submitted array job \([0-9][0-9]*\):.*/\1/p')
  REPORT=$(echo "$out" | sed -n 's/^submitted report job \([0-9][0-9]*\):.*/\1/p')
  [[ -n "$ARRAY" && -n "$REPORT" ]] || fail "tune_array.sh submit printed no job ids: $out"
  echo "$out" | grep -qF "logs: $dir/logs/xsq-tune-${ARRAY}_<task>.log" ||
    fail "tune_array.sh submit does not say where the logs are: $out"
}

# check_study JOURNAL N LOCAL_REPORT REPORT: the study's trials and the report (see above); LOCAL
# "-": no report to compare the form with.
check_study() {
  "$RUNNER" - "$@" <<'EOF'
import sys

import optuna
import xsq.tune as T

journal, n, local, report = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
optuna.logging.set_verbosity(optuna.logging.WARNING)
study = optuna.load_study(study_name="xsq-tune", storage=T._open_storage(optuna,
                                                                          "journal:" + journal))
trials = study.get_trials()
done = [t for t in trials if t.state.name in ("COMPLETE", "PRUNED")]
failed = [t for t in trials if t.state.name == "FAIL"]
assert len(done) == n, "%d finished trials, not %d" % (len(done), n)
assert sorted(t.number for t in trials) == list(range(len(trials))), "numbers repeat or skip"
assert len(done) + len(failed) == len(trials), [t.state.name for t in trials]
# Each failed trial that had its whole configuration ran it again. One the SIGTERM cut between
# two suggestions never had a configuration (xsq.tune's _rerun_pending leaves it: a new trial
# fills the budget); the cancel often lands there, right after a trial's line in the log.
names = set().union(*(t.params for t in done))  # the space's parameters
partial = [f for f in failed if set(f.params) != names]
for f in failed:
    if f in partial:
        continue
    assert any(t.user_attrs.get("xsq.rerun_of") == f.number and t.params == f.params
               for t in done), "failed trial %d was not run again" % f.number
settings = study.user_attrs["xsq.tune"]
for t in done:
    runs = T.evaluate(t.params, settings["envs"], settings["seeds"], "xsq", settings["steps"],
                      settings["eval_every"], settings["eval_episodes"], threads=1)
    for k, v in t.intermediate_values.items():
        assert T._summary(runs[:k + 1], "steps")["mean"] == v, (t.number, k)
    if t.state.name == "COMPLETE":
        assert T._summary(runs, "steps")["mean"] == t.value, t.number


def form(path):
    return [line for line in open(path).read().splitlines() if line.startswith("#")
            or line.startswith("|--") or line.startswith("| configuration |")
            or line.startswith("| trial |")]


assert local == "-" or form(report) == form(local), "the report's form differs from the " \
    "one-process run's"
print("  %d finished trials, numbered 0-%d, %d failed and run again (%d more cut before all "
      "their parameters were suggested); every value reproduced alone%s"
      % (len(done), len(trials) - 1, len(failed) - len(partial), len(partial),
                   "; the report has the one-process form" if local != "-" else ""))
EOF
}

ran_total() { # LOG...: the trials the workers say they ran, added up
  sed -n 's/^worker done: ran \([0-9]*\) trial.*/\1/p' "$@" | awk '{s += $1} END {print s + 0}'
}

# ---- the local run: one process, the report to compare the form with
t0=$SECONDS
"$RUNNER" -m xsq.tune "${TUNE[@]}" --trials 8 --storage "$WORK/local.db" --threads 1 \
  --out "$WORK/local" --quiet >"$WORK/local.log" 2>&1 ||
  fail "the local tuning run failed: $(cat "$WORK/local.log")"
note "local run: 8 trials and the report in $((SECONDS - t0)) s"

# ---- 1. 8 trials over 3 workers
S1=$WORK/tune
mkdir -p "$S1"
t0=$SECONDS
tune_submit "$S1" 3 "${TUNE[@]}" --trials 8
wait_finished "$ARRAY" "$REPORT"
expect_states "$ARRAY" "1 COMPLETED" "2 COMPLETED" "3 COMPLETED"
expect_states "$REPORT" "- COMPLETED"
note "study: array job $ARRAY (3 workers) and report job $REPORT done in $((SECONDS - t0)) s"
for i in 1 2 3; do
  log=$S1/logs/xsq-tune-${ARRAY}_$i.log
  grep -q "^xsq.tune: worker $i of journal:$S1/study.journal " "$log" || fail "$log: no worker line"
  grep -q "^worker done: ran [0-9]* trial(s); the study holds " "$log" ||
    fail "$log: the worker did not finish: $(cat "$log")"
done
total=$(ran_total "$S1"/logs/xsq-tune-"${ARRAY}"_*.log)
((total == 8)) || fail "the workers ran $total trials, not 8"
note "workers ran $(sed -n 's/^worker done: ran \([0-9]*\) .*/\1/p' "$S1"/logs/xsq-tune-"${ARRAY}"_*.log |
  tr '\n' ' ')trial(s)"
rlog=$S1/logs/xsq-tune-report-$REPORT.log
grep -q "^$S1/tuning/tuning.md$" "$rlog" || fail "the report job wrote no report: $(cat "$rlog")"
if grep -qE "^trial [0-9]+(: .* \(best | pruned after)" "$rlog"; then fail "the report job ran trials: $(cat "$rlog")"; fi
check_study "$S1/study.journal" 8 "$WORK/local/tuning.md" "$S1/tuning/tuning.md" ||
  fail "the study of the array"
note "$S1/tuning/tuning.md written by the report job"

# ---- 2. 12 trials over 2 workers, worker 1 cancelled while it runs trials
S2=$WORK/cancelled
mkdir -p "$S2"
t0=$SECONDS
# Longer trials (scenario 3, 20,000 steps: about a second each), so that the cancel lands in one.
SLOW=(--param xsq.delta=0.6:0.95 --param xsq.threshold=linear,visits --env scenario:3
  --seeds 0-5 --heldout-seeds 100-103 --steps 20000 --eval-episodes 3 --startup-trials 3
  --heartbeat 2 --trials 12)
tune_submit "$S2" 2 "${SLOW[@]}"
log1=$S2/logs/xsq-tune-${ARRAY}_1.log
until [[ -f "$log1" ]] && grep -q "^trial [0-9]*: " "$log1"; do
  case "$(states "${ARRAY}_1")" in
    *COMPLETED* | *FAILED* | *CANCELLED*) fail "worker 1 ended before it could be cancelled" ;;
  esac
  ((SECONDS < DEADLINE)) || fail "worker 1 never ran a trial"
  sleep 0.05
done
scancel "${ARRAY}_1"
note "cancelled worker ${ARRAY}_1 after its first trial"
wait_finished "$ARRAY" "$REPORT"
expect_states "$ARRAY" "1 CANCELLED" "2 COMPLETED"
expect_states "$REPORT" "- COMPLETED"
rlog=$S2/logs/xsq-tune-report-$REPORT.log
grep -q "^$S2/tuning/tuning.md$" "$rlog" || fail "the report job wrote no report: $(cat "$rlog")"
# scancel's SIGTERM ends the worker as a Ctrl-C does: its running trial marked failed, exit 130.
grep -q "^xsq.tune: interrupted; run the same command again to resume" "$log1" ||
  fail "$log1: the cancelled worker did not end as interrupted: $(cat "$log1")"
check_study "$S2/study.journal" 12 - "$S2/tuning/tuning.md" ||
  fail "the study with a cancelled worker"
note "cancelled: worker 1 cut, worker 2 and the report job (afterany) completed the study in" \
  "$((SECONDS - t0)) s"
note "PASS"
