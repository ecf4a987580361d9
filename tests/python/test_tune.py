"""xsq.tune: the protocol's metric and objectives, the search space's checks, the thread pool's
determinism, pruning reports, storage checks, resumption after an interruption, held-out validation
and the report. Tiny budgets (a few thousand steps, a few seeds): seconds in all."""

import math
import os
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

optuna = pytest.importorskip(
    "optuna", reason="optuna is not installed: apt-get install python3-optuna (xsq.tune skipped)")

import xsq  # noqa: E402
import xsq.tune as T  # noqa: E402

optuna.logging.set_verbosity(optuna.logging.WARNING)

# A tiny protocol: scenario 1, 3000 steps, evaluations every 500 steps on 3 episodes.
TINY = dict(envs=["scenario:1"], steps=3000, eval_every=500, eval_episodes=3, threads=2)
SPACE = {"xsq.delta": (0.6, 0.95), "xsq.threshold": ["linear", "visits"],
         "xsq.threshold.n_conf": (1, 40)}


@pytest.fixture
def tmp_path(memory_tmp_path):
    """This module's scratch folders are in memory where possible (conftest.py)."""
    return memory_tmp_path


def curve(values, every=500):
    return np.array([[i * every, v] for i, v in enumerate(values)], dtype=float)


# ----------------------------------------------------------------------------- the metric

def test_first_stable_maximum_follows_the_documented_formula():
    # M = max_k min(R_k..R_K): the last value; its step where the curve last rose to it for good.
    assert T.first_stable_maximum(curve([-200, 50, 94, 80, 94, 94])) == (94.0, 2000)
    assert T.first_stable_maximum(curve([-200, 94, 94, 90])) == (90.0, 500)
    assert T.first_stable_maximum(curve([5, 5, 5])) == (5.0, 0)  # flat from the start: step 0
    assert T.first_stable_maximum(curve([-200, -200])) == (-200.0, 0)
    with pytest.raises(ValueError, match="non-empty"):
        T.first_stable_maximum(np.zeros((0, 2)))


def test_objectives_charge_failed_runs_the_budget():
    ok = T.RunResult("e", 0, 94.0, 2500, False, 94.0, 50.0, 8000)
    bad = T.RunResult("e", 1, -200.0, 0, True, -200.0, -200.0, 8000)
    assert T.score(ok, "steps") == 2500 and T.score(bad, "steps") == 8000
    assert T.score(ok, "return") == 94.0 and T.score(bad, "auc") == -200.0
    with pytest.raises(T.TuningError, match="unknown objective 'speed'"):
        T.score(ok, "speed")


def test_steps_to_level_follows_the_documented_definition():
    # The first point from which the curve never drops below L.
    assert T.steps_to_level(curve([-200, 50, 92, 95, 94]), 91.06) == (True, 1000)
    # Reached at point 1, below at point 2, back for good from point 3.
    assert T.steps_to_level(curve([-200, 95, 80, 93, 94]), 91.06) == (True, 1500)
    # Ending below L: not reached, censored at the last point (the budget).
    assert T.steps_to_level(curve([-200, 95, 80]), 91.06) == (False, 1000)
    # Ties: R >= L counts; a curve at L from the start reaches it at step 0.
    assert T.steps_to_level(curve([91, 91, 91]), 91.0) == (True, 0)
    assert T.steps_to_level(curve([-200, 90.99, 91]), 91.0) == (True, 1000)
    with pytest.raises(ValueError, match="finite"):
        T.steps_to_level(curve([1, 2]), float("nan"))


def test_the_level_objective_charges_runs_that_never_reach_it_the_budget():
    reached = T.RunResult("e", 0, 94.0, 2500, False, 94.0, 50.0, 8000, 2000, True)
    censored = T.RunResult("e", 1, 90.0, 500, False, 90.0, 40.0, 8000, 8000, False)
    assert T.score(reached, "level") == 2000 and T.score(censored, "level") == 8000
    assert T.OBJECTIVES["level"][0] == "minimize"
    with pytest.raises(T.TuningError, match="has no level"):
        T.score(T.RunResult("e", 0, 94.0, 2500, False, 94.0, 50.0, 8000), "level")


def test_default_levels_are_the_runners():
    # optimum - 1 % of (optimum - failure return): 94 - 2.94, 88 - 2.88, 81 - 2.81.
    assert T.env_spec("scenario:1").level == pytest.approx(91.06)
    assert T.env_spec("scenario:2").level == pytest.approx(85.12)
    assert T.env_spec("scenario:3").level == pytest.approx(78.19)
    assert T.env_spec("cliffwalking").level == pytest.approx(-13 - 0.01 * 187)
    corridor = xsq.Env.from_callbacks([[0.0], [1.0]], [[0.0]], lambda rng: 0,
                                      lambda s, a, rng: (0, -1.0, False), max_steps=10)
    assert T.default_level(corridor) is None  # no model


def test_level_runs_and_a_tiny_level_study(tmp_path):
    runs = T.evaluate({}, ["scenario:1"], [0, 1], "q", steps=3000, eval_every=500,
                      eval_episodes=3, threads=1)
    level = T.env_spec("scenario:1").level
    for r in runs:
        env = xsq.Env.scenario(1)
        c = xsq.Agent("q", env, {}).train(env, 3000, 500, 3, seed=r.seed)
        assert (r.level_reached, r.level_step) == T.steps_to_level(c, level)
    result = T.tune({"xsq.delta": (0.6, 0.95)}, seeds=range(2), n_trials=2, objective="level",
                    heldout_seeds=(), **TINY)
    assert result.settings["objective"] == "level"
    assert result.settings["levels"] == [pytest.approx(91.06)]
    for t in result.study.trials:
        assert 0 <= t.value <= 3000
    # An explicit level: every run of scenario 1 reaches -200 at step 0.
    easy = T.tune({"xsq.delta": (0.6, 0.95)}, seeds=range(2), n_trials=1, objective="level",
                  heldout_seeds=(), level=-200.0, **TINY)
    assert easy.study.trials[0].value == 0.0
    with pytest.raises(T.TuningError, match="not one of the environments"):
        T.tune(SPACE, seeds=range(2), n_trials=1, objective="level", heldout_seeds=(),
               level={"scenario:9": 1.0}, **TINY)
    with pytest.raises(T.TuningError, match="a finite number"):
        T.tune(SPACE, seeds=range(2), n_trials=1, objective="level", heldout_seeds=(),
               level=float("inf"), **TINY)


def test_runs_are_the_library_protocol():
    # evaluate() gives what Agent.train and the documented metric give, run by run.
    runs = T.evaluate({"xsq.delta": 0.7}, ["scenario:1"], [3, 4], "xsq", steps=3000,
                      eval_every=500, eval_episodes=3, threads=1)
    for r in runs:
        env = xsq.Env.scenario(1)
        c = xsq.Agent("xsq", env, {"xsq.delta": 0.7}).train(env, 3000, 500, 3, seed=r.seed)
        assert (r.m, r.step) == T.first_stable_maximum(c)
        assert r.final == c[-1, 1] and r.failed == (r.m <= -200) and r.budget == 3000
        auc = np.trapz(c[:, 1], c[:, 0]) / 3000
        assert r.auc == pytest.approx(auc)


def test_failure_returns_of_the_builtin_environments():
    # From libxsq (xsq_env_failure_return), for any environment with a model.
    assert xsq.Env.scenario(1).failure_return == -200.0
    assert xsq.Env.create("taxi").failure_return == -200.0
    corridor = xsq.Env.from_callbacks([[0.0], [1.0]], [[0.0]], lambda rng: 0,
                                      lambda s, a, rng: (0, -1.0, False), max_steps=10)
    assert corridor.failure_return is None  # no model
    assert T.env_spec("scenario:2").failure_return == -200.0
    assert T.env_spec("cliffwalking").failure_return == -200.0  # -max_steps, not 200 x -100
    assert T.env_spec("frozenlake").failure_return == 0.0
    spec = T.env_spec("cliffwalking:max_steps=50@1234")
    assert (spec.label, spec.steps, spec.failure_return) == ("cliffwalking:max_steps=50", 1234,
                                                             -50.0)


def test_results_do_not_depend_on_the_thread_count():
    args = ({"xsq.delta": 0.75, "xsq.threshold": "visits"}, ["scenario:1", "scenario:2"],
            range(5), "xsq", 2500, 500, 3)
    one = T.evaluate(*args, threads=1)
    assert one == T.evaluate(*args, threads=2) == T.evaluate(*args, threads=4)
    assert [(r.seed, r.env) for r in one] == [(s, e) for s in range(5)
                                              for e in ("scenario:1", "scenario:2")]


def test_on_seed_stops_the_remaining_runs():
    seen = []

    def stop_after_two(i, runs):
        seen.append((i, len(runs)))
        return i == 1

    runs = T.evaluate({}, ["scenario:1", "scenario:3"], range(10), "q", 2000, 500, 2,
                      threads=2, on_seed=stop_after_two)
    assert seen == [(0, 2), (1, 4)] and len(runs) == 4


# ----------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("space, message", [
    ({"xsq.nope": (0.1, 0.2)}, "unknown configuration key 'xsq.nope'"),
    ({"xsq.delta": (0.9, 0.6)}, r"empty range \(0.9, 0.6\)"),
    ({"xsq.clip": (0.3, 0.3)}, "empty range"),
    ({"xsq.delta": (0.5, 1.5)}, "upper bound 1.5 of key 'xsq.delta' is not accepted"),
    ({"alpha": (0.0, 0.5)}, "lower bound 0.0 of key 'alpha' is not accepted"),
    ({"xsq.threshold.n_conf": (0, 10)}, "lower bound 0 of key 'xsq.threshold.n_conf'"),
    ({"xsq.threshold.n_conf": (1.5, 10.0)}, "integer key: its range needs integer bounds"),
    ({"xsq.threshold": ("linear", "visits")}, "string key: give a list of choices"),
    ({"xsq.threshold": []}, "list of choices is empty"),
    ({"xsq.threshold": ["linear", "bogus"]}, "choice 'bogus' of key 'xsq.threshold'"),
    ({"xsq.threshold": ["linear", "linear"]}, "repeated choices"),
    ({"xsq.iota": (0.0, 0.1, "log")}, "log range needs lo > 0"),
    ({"xsq.delta": 0.7}, "give a range tuple"),
    ({}, "non-empty mapping"),
])
def test_bad_spaces_are_clear_errors_before_any_trial(space, message, tmp_path):
    db = tmp_path / "s.db"
    with pytest.raises(T.TuningError, match=message):
        T.tune(space, seeds=range(2), n_trials=2, storage=str(db), heldout_seeds=(), **TINY)
    assert not db.exists()  # nothing ran, nothing was created


def test_keys_refused_by_the_environment_are_found_before_any_trial(tmp_path):
    # env.grid.actions takes any integer at set time; the grid world refuses 3 when it is built.
    with pytest.raises(T.TuningError, match="env.grid.actions=3 is refused on scenario:1"):
        T.tune({"env.grid.actions": [3, 8]}, seeds=range(2), n_trials=1, heldout_seeds=(), **TINY)


def test_other_bad_input(tmp_path):
    with pytest.raises(T.TuningError, match="also search seeds"):
        T.tune(SPACE, seeds=range(5), heldout_seeds=range(4, 8), n_trials=1, **TINY)
    with pytest.raises(T.TuningError, match="scenario:1, scenario:2 and scenario:3"):
        T.tune(SPACE, envs=["scenario:4"], seeds=range(2), n_trials=1)
    with pytest.raises(T.TuningError, match="environment 'nowhere'"):
        T.env_spec("nowhere")
    with pytest.raises(T.TuningError, match="unknown algorithm 'zz'"):
        T.tune(SPACE, seeds=range(2), n_trials=1, algorithm="zz", heldout_seeds=(), **TINY)
    with pytest.raises(T.TuningError, match="both in the search space and fixed"):
        T.tune(SPACE, seeds=range(2), n_trials=1, base={"xsq.delta": 0.8}, **TINY)
    with pytest.raises(T.TuningError, match="fixed value 7.0 of key 'gamma'"):
        T.tune(SPACE, seeds=range(2), n_trials=1, base={"gamma": 7.0}, **TINY)


def test_a_storage_that_is_not_an_optuna_database_is_refused_and_left_alone(tmp_path):
    text = tmp_path / "notes.db"
    text.write_text("hello\n")
    with pytest.raises(T.TuningError, match="notes.db is not an Optuna database"):
        T.tune(SPACE, seeds=range(2), n_trials=1, storage=str(text), **TINY)
    other = tmp_path / "other.db"
    con = sqlite3.connect(str(other))
    con.execute("CREATE TABLE people (name TEXT)")
    con.commit()
    con.close()
    with pytest.raises(T.TuningError, match="SQLite database but not an Optuna one.*people"):
        T.tune(SPACE, seeds=range(2), n_trials=1, storage="sqlite:///" + str(other), **TINY)
    con = sqlite3.connect(str(other))
    assert [r[0] for r in con.execute("SELECT name FROM sqlite_master")] == ["people"]
    con.close()
    with pytest.raises(T.TuningError, match="does not exist"):
        T.tune(SPACE, seeds=range(2), n_trials=1, storage=str(tmp_path / "no" / "s.db"), **TINY)


# ----------------------------------------------------------------------------- the study

def finished(study):
    return [(t.params, t.value, t.state.name) for t in study.get_trials()
            if t.state.name in ("COMPLETE", "PRUNED")]


def run(db, n, **kw):
    args = dict(TINY, seeds=range(6), n_trials=n, heldout_seeds=(), storage=str(db),
                n_startup_trials=3)
    args.update(kw)
    return T.tune(SPACE, **args)


def test_intermediate_values_are_reported_per_seed(tmp_path):
    study = run(tmp_path / "a.db", 7).study
    assert len(finished(study)) == 7
    for t in study.get_trials():
        if t.state.name == "COMPLETE":
            assert sorted(t.intermediate_values) == list(range(6))
            assert t.intermediate_values[5] == pytest.approx(t.value)
        elif t.state.name == "PRUNED":
            assert 4 <= len(t.intermediate_values) < 6  # pruned from the 4th seed on


def test_resumption_after_an_interruption_gives_the_uninterrupted_trials(tmp_path, monkeypatch):
    whole = finished(run(tmp_path / "whole.db", 6).study)
    # Interrupted during the 3rd trial (as Ctrl-C would): KeyboardInterrupt propagates, the trial
    # is marked failed, and the resumed study runs the same configurations as the whole one.
    calls = [0]
    real = T._one_run

    def interrupt(*args, **kw):
        calls[0] += 1
        if calls[0] == 2 * 6 + 2:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(T, "_one_run", interrupt)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "cut.db", 6)
    monkeypatch.setattr(T, "_one_run", real)
    study = optuna.load_study(study_name="xsq-tune", storage="sqlite:///%s" % (tmp_path / "cut.db"))
    assert finished(study) == whole[:2]
    assert [t.state.name for t in study.get_trials()][-1] == "FAIL"
    assert finished(run(tmp_path / "cut.db", 6).study) == whole
    # Interrupted inside Optuna's storage (a Ctrl-C landing in trial.report's SQLite statement
    # leaves its lock held, so telling the trial failed is refused): the interrupt is still what
    # propagates (not the storage's error), the trial stays RUNNING, and resuming completes it.

    def report_interrupted(self, value, step):
        raise KeyboardInterrupt

    def tell_refused(self, trial, values=None, state=None, **kw):
        raise optuna.exceptions.StorageInternalError("database is locked (for the test)")

    monkeypatch.setattr(optuna.trial.Trial, "report", report_interrupted)
    monkeypatch.setattr(optuna.study.Study, "tell", tell_refused)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "locked.db", 6)
    monkeypatch.undo()
    locked = optuna.load_study(study_name="xsq-tune",
                               storage="sqlite:///%s" % (tmp_path / "locked.db"))
    assert [t.state.name for t in locked.get_trials()] == ["RUNNING"]
    assert finished(run(tmp_path / "locked.db", 6).study) == whole
    # A process killed mid-trial leaves it RUNNING: the resumed study fails it and goes on.
    run(tmp_path / "kill.db", 4)
    killed = optuna.load_study(study_name="xsq-tune",
                               storage="sqlite:///%s" % (tmp_path / "kill.db"))
    killed.ask()
    resumed = run(tmp_path / "kill.db", 6).study
    assert finished(resumed) == whole
    assert sum(t.state.name == "FAIL" for t in resumed.get_trials()) == 1
    # A finished study runs no trial again.
    assert finished(run(tmp_path / "kill.db", 6).study) == whole


def test_resuming_with_other_settings_is_refused(tmp_path):
    run(tmp_path / "s.db", 1)
    with pytest.raises(T.TuningError, match="other settings \\(seeds differ\\)"):
        run(tmp_path / "s.db", 2, seeds=range(7))


def test_validation_report_and_figures(tmp_path):
    res = T.tune(SPACE, seeds=range(3), n_trials=4, heldout_seeds=range(100, 103),
                 heldout_envs=["cliffwalking@2000"], top=2, out_dir=str(tmp_path / "out"),
                 n_startup_trials=2, **TINY)
    names = [v["name"] for v in res.validation]
    assert len(names) == 4 and names[2:] == ["xsq defaults", "q defaults"]
    best = res.validation[0]
    assert best["search"]["mean"] == pytest.approx(res.study.best_value)
    assert list(best["heldout"]) == ["scenario:1", "cliffwalking"]
    assert best["heldout"]["scenario:1"]["runs"] == 3
    # The held-out score is a re-run on the held-out seeds, not the search score.
    again = T.evaluate(best["values"], ["scenario:1"], range(100, 103), "xsq", 3000, 500, 3)
    assert best["heldout"]["scenario:1"]["mean"] == pytest.approx(np.mean([r.step if not r.failed
                                                                           else 3000
                                                                           for r in again]))
    assert res.validation[3]["search"] is None  # Q-learning was not searched
    text = (tmp_path / "out" / "tuning.md").read_text()
    for part in ("## Search score and held-out score", "## Held-out tables", "## Best "
                 "configurations", "## Parameter importances", "![Optimisation history]",
                 "against q defaults on the held-out seeds", "Holm p"):
        assert part in text
    assert (tmp_path / "out" / "history.png").stat().st_size > 1000
    assert (tmp_path / "out" / "slices.png").stat().st_size > 1000
    assert abs(sum(res.importances.values()) - 1) < 1e-9 and set(res.importances) == set(SPACE)


def test_the_wilcoxon_test_is_the_runners():
    # Exact: five positive differences, P(W+ = 15) = 1/32 on each side.
    assert T._wilcoxon_p([1, 2, 3, 4, 5]) == (15.0, 0.0, 0.0625)
    # Zeros are dropped; one negative of rank 1 among six: W+ = 20, P(W+ >= 20) = 2/64.
    assert T._wilcoxon_p([0, -1, 2, 3, 4, 5, 6, 0]) == (20.0, 1.0, 0.0625)
    # Ties: the normal approximation with the tie and continuity corrections (scipy's
    # wilcoxon(d, correction=True, mode="approx") gives the same p).
    wp, wm, p = T._wilcoxon_p([500, 500, -500, 1000, 1500, 1500, 2000, 2500])
    assert (wp, wm) == (34.0, 2.0)
    var = 8 * 9 * 17 / 24 - ((3 ** 3 - 3) + (2 ** 3 - 2)) / 48
    assert p == pytest.approx(math.erfc((abs(34 - 18) - 0.5) / math.sqrt(var) / math.sqrt(2)))
    assert p == pytest.approx(0.028972768135078587)
    assert T._wilcoxon_p([0, 0]) == (0.0, 0.0, 1.0)
    assert T._holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])


def test_report_verdicts_are_paired_and_check_the_plateau():
    seeds = range(20)
    base = [(s, 1000.0 + 10 * s, 88.0) for s in seeds]
    faster = [(s, 700.0 + 10 * s + (s % 3), 88.0) for s in seeds]   # 300 fewer, same M
    lower = [(s, 700.0 + 10 * s + (s % 3), 87.0 - 0.01 * s) for s in seeds]  # and M lower
    noisy = [(s, 1000.0 + 10 * s + (50 if s % 2 else -50) + s, 88.0) for s in seeds]
    row = lambda runs: {"heldout_runs": {"e": runs}}  # noqa: E731
    (v1,), (v2,), (v3,) = T._paired_verdicts(row(faster), [row(base)], "steps"), \
        T._paired_verdicts(row(lower), [row(base)], "steps"), \
        T._paired_verdicts(row(noisy), [row(base)], "steps")
    assert v1[0][1].startswith("better (median difference -299")
    assert v2[0][1].startswith("better but lower (")
    assert v3[0][1].startswith("no detectable difference (")
    # The other way round it is worse; for "return" a larger value is better.
    assert T._paired_verdicts(row(base), [row(faster)], "level")[0][0][1].startswith("worse")
    assert T._paired_verdicts(row(base), [row(faster)], "return")[0][0][1].startswith("better (")
    with pytest.raises(T.TuningError, match="other seeds"):
        T._paired_verdicts(row(base), [row(faster[1:] + faster[:1])], "steps")


def test_importance_fallback_without_sklearn():
    try:
        import sklearn  # noqa: F401
        pytest.skip("scikit-learn is installed: Optuna's own fANOVA is used")
    except ImportError:
        pass
    study = optuna.create_study()
    for x, c, v in [(0.1, "a", 1.0), (0.2, "a", 1.1), (0.3, "b", 5.0), (0.4, "b", 5.2),
                    (0.5, "a", 0.9), (0.6, "b", 5.1)]:
        study.enqueue_trial({"x": x, "c": c})
        t = study.ask({"x": optuna.distributions.FloatDistribution(0, 1),
                       "c": optuna.distributions.CategoricalDistribution(["a", "b"])})
        study.tell(t, v)
    imp, method = T._importances(study, optuna)
    assert method.startswith("fallback") and imp["c"] > imp["x"]


def test_parse_seeds():
    assert T.parse_seeds("0-3") == [0, 1, 2, 3] and T.parse_seeds("3") == [0, 1, 2]
    assert T.parse_seeds("1,5-6") == [1, 5, 6]
    with pytest.raises(T.TuningError, match="empty range"):
        T.parse_seeds("5-2")


def test_command_line(tmp_path):
    env = dict(os.environ)
    cmd = [sys.executable, "-m", "xsq.tune", "--param", "xsq.delta=0.6:0.9", "--param",
           "xsq.threshold=linear,visits", "--env", "scenario:1", "--seeds", "0-1",
           "--heldout-seeds", "10-11", "--steps", "2000", "--eval-episodes", "2", "--trials",
           "2", "--storage", str(tmp_path / "c.db"), "--out", str(tmp_path / "o"), "--quiet"]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "best trial" in done.stdout and (tmp_path / "o" / "tuning.md").exists()
    assert "python3 -m xsq.tune --param xsq.delta=0.6:0.9" in (tmp_path / "o" /
                                                               "tuning.md").read_text()
    bad = subprocess.run(cmd[:3] + ["--param", "xsq.delta=0.9:0.6"], env=env,
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "empty range (0.9, 0.6)" in bad.stderr


def test_ctrl_c_after_the_last_trial_ends_like_any_other(tmp_path, monkeypatch, capsys):
    # A SIGINT that lands after the study's last trial, while the report is written or the best
    # trial read from the storage: status 130 and the resume message, not a traceback.
    args = ["--param", "xsq.delta=0.6:0.9", "--env", "scenario:1", "--seeds", "0-1",
            "--heldout-seeds", "none", "--steps", "2000", "--eval-episodes", "2", "--trials", "2",
            "--storage", str(tmp_path / "k.db"), "--quiet"]

    def interrupt(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(T, "write_report", interrupt)
    assert T.main(args + ["--out", str(tmp_path / "o")]) == 130
    err = capsys.readouterr().err
    assert "interrupted; run the same command again to resume" in err and "Traceback" not in err
    monkeypatch.undo()
    # The study is complete: the same command (no report this time) finishes at once with it.
    assert T.main(args) == 0
    assert "best trial" in capsys.readouterr().out


def test_public_names_have_docstrings_and_the_module_loads_lazily():
    assert xsq.tune is T
    missing = []
    for name in T.__all__:
        obj = getattr(T, name)
        if isinstance(obj, (dict, tuple)):
            continue
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if isinstance(obj, type):
            for attr, member in vars(obj).items():
                if (not attr.startswith("_") and callable(member)
                        and not (member.__doc__ or "").strip()):
                    missing.append("%s.%s" % (name, attr))
    assert not missing, "public names without a docstring: %s" % missing


def test_ctrl_c_then_the_same_command_resumes(tmp_path):
    # A real SIGINT to the command during its third trial: exit 130 with two trials stored; the
    # same command again completes the study with the trials of a run never interrupted.
    import signal

    args = ["--param", "xsq.delta=0.6:0.9", "--param", "xsq.clip=0.1:0.6", "--env", "scenario:1",
            "--seeds", "0-2", "--heldout-seeds", "none", "--steps", "6000", "--eval-episodes", "2",
            "--trials", "5", "--startup-trials", "2", "--quiet"]

    def trials(db):
        return finished(optuna.load_study(study_name="xsq-tune", storage="sqlite:///%s" % db))

    whole = tmp_path / "whole.db"
    assert T.main(args + ["--storage", str(whole)]) == 0
    # The child is the command's own main(); its only change: the third trial's evaluation tells
    # the test it has started and waits for the signal, so the Ctrl-C lands inside a trial on any
    # machine (polling the study for two finished trials let a fast machine finish all five first).
    child = (
        "import sys, time\n"
        "import xsq.tune as T\n"
        "real, calls = T.evaluate, []\n"
        "def evaluate(*a, **k):\n"
        "    calls.append(1)\n"
        "    if len(calls) == 3:\n"
        "        open(sys.argv[1], 'w').close()\n"
        "        time.sleep(120)\n"
        "    return real(*a, **k)\n"
        "T.evaluate = evaluate\n"
        "sys.exit(T.main(sys.argv[2:]))\n")
    cut, started = tmp_path / "cut.db", tmp_path / "third-trial"
    # SIGINT's default disposition in the child: a shell's background job (nohup, `&`) starts
    # with SIGINT ignored, and Python then installs no KeyboardInterrupt handler.
    proc = subprocess.Popen([sys.executable, "-c", child, str(started)] + args +
                            ["--storage", str(cut)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 240
        while not started.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert started.exists(), "the child never reached its third trial: %s" % (
            proc.poll(), )
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130 and "run the same command again to resume" in err, err
    assert "Traceback" not in err, err
    assert len(trials(cut)) == 2
    assert T.main(args + ["--storage", str(cut)]) == 0
    assert trials(cut) == trials(whole)


def test_a_run_the_library_refuses_mid_study_stops_it_with_the_reason(tmp_path, monkeypatch):
    def refuse(*args, **kw):
        raise xsq.XsqValueError(1, "refused for the test")

    monkeypatch.setattr(T, "_one_run", refuse)
    with pytest.raises(T.TuningError, match="trial 0 .* failed: .*refused for the test; the study "
                                            "stops here"):
        run(tmp_path / "r.db", 2)
    study = optuna.load_study(study_name="xsq-tune", storage="sqlite:///%s" % (tmp_path / "r.db"))
    assert [t.state.name for t in study.get_trials()] == ["FAIL"]
