"""xsq.tune on a cluster: the journal storage, worker mode (--worker), several worker processes
on one study, a worker killed mid-trial, the locks. Tiny studies (scenario 1, 3000 steps, a few
seeds and trials): about half a minute in all."""

import os
import signal
import subprocess
import sys
import threading
import time
import types

import pytest

optuna = pytest.importorskip(
    "optuna", reason="optuna is not installed: apt-get install python3-optuna (xsq.tune skipped)")

import xsq.tune as T  # noqa: E402

optuna.logging.set_verbosity(optuna.logging.WARNING)

SPACE = {"xsq.delta": (0.6, 0.95), "xsq.threshold": ["linear", "visits"]}
TINY = dict(envs=["scenario:1"], steps=3000, eval_every=500, eval_episodes=3, threads=1,
            seeds=range(6), heldout_seeds=(), n_startup_trials=3)
# The same study as a command.
ARGS = ["--param", "xsq.delta=0.6:0.95", "--param", "xsq.threshold=linear,visits", "--env",
        "scenario:1", "--steps", "3000", "--eval-episodes", "3", "--seeds", "0-5",
        "--startup-trials", "3", "--threads", "1", "--quiet"]


@pytest.fixture
def tmp_path(memory_tmp_path):
    """This module's scratch folders are in memory where possible (conftest.py)."""
    return memory_tmp_path


def finished(study):
    return [(t.number, t.params, t.value, t.state.name) for t in study.get_trials()
            if t.state.name in ("COMPLETE", "PRUNED")]


def journal(path):
    return T._open_storage(optuna, "journal:%s" % path)


def load(path):
    return optuna.load_study(study_name="xsq-tune", storage=journal(path))


def command(*extra):
    env = dict(os.environ)
    return [sys.executable, "-m", "xsq.tune"] + ARGS + list(extra), env


def check_values_are_pure(study, seeds=range(6)):
    """Every trial's stored value (a pruned one's running means) is what its configuration gives
    when run again alone on the same seeds: bit for bit."""
    seeds = list(seeds)
    for t in study.get_trials():
        if t.state.name not in ("COMPLETE", "PRUNED"):
            continue
        runs = T.evaluate(t.params, ["scenario:1"], seeds, "xsq", 3000, 500, 3, threads=1)
        for k, v in t.intermediate_values.items():
            assert T._summary(runs[:k + 1], "steps")["mean"] == v, (t.number, k)
        if t.state.name == "COMPLETE":
            assert T._summary(runs, "steps")["mean"] == t.value, t.number


def headings(text):
    """A report's form: its headings and table header rows, without the numbers."""
    return [line for line in text.splitlines() if line.startswith("#") or line.startswith("|--")
            or line.startswith("| configuration |") or line.startswith("| trial |")]


# ----------------------------------------------------------------------------- one worker

def test_one_worker_gives_the_study_of_one_process(tmp_path):
    # The same sampler seed: a single worker on a journal runs the trials (numbers, parameters,
    # values, pruned or not) of today's single process on SQLite, and so does a plain run on the
    # journal.
    today = T.tune(SPACE, n_trials=8, storage=str(tmp_path / "today.db"), **TINY).study
    assert any(t.state.name == "PRUNED" for t in today.get_trials())
    res = T.tune(SPACE, n_trials=8, storage="journal:%s" % (tmp_path / "w.journal"), worker=True,
                 **TINY)
    assert res.validation == [] and res.settings["trials_run"] == 8
    assert finished(load(tmp_path / "w.journal")) == finished(today)
    plain = T.tune(SPACE, n_trials=8, storage="journal:%s" % (tmp_path / "p.journal"), **TINY)
    assert finished(plain.study) == finished(today)
    # A worker on a finished study runs nothing.
    again = T.tune(SPACE, n_trials=8, storage="journal:%s" % (tmp_path / "w.journal"),
                   worker=True, **TINY)
    assert again.settings["trials_run"] == 0 and finished(again.study) == finished(today)


# ----------------------------------------------------------------------------- several workers

def test_three_concurrent_workers_share_one_study(tmp_path):
    store = "journal:%s" % (tmp_path / "s.journal")
    n = 9
    cmd, env = command("--trials", str(n), "--storage", store, "--heartbeat", "1")
    procs = [subprocess.Popen(cmd + ["--worker"], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    outs = [p.communicate(timeout=180) for p in procs]
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err
        assert "worker done: ran " in out and "Traceback" not in err
    ran = [int(out.split("worker done: ran ")[1].split()[0]) for out, _ in outs]
    assert sum(ran) == n, ran
    study = load(tmp_path / "s.journal")
    trials = study.get_trials()
    # Exactly n trials, each number once, every one finished: none failed, none left over.
    assert sorted(t.number for t in trials) == list(range(n))
    assert all(t.state.name in ("COMPLETE", "PRUNED") for t in trials)
    assert len({tuple(sorted(t.params.items())) for t in trials}) == n  # n configurations
    # Each sampler seeded from the trials finished or running when it was asked for: with no
    # failure, that is the trial's number (counted from one snapshot of the study, under the
    # ask lock: two reads once let a trial finishing in between be counted in neither).
    assert [t.user_attrs["xsq.worker"]["sampler_count"] for t in trials] == list(range(n))
    check_values_are_pure(study)
    # The run without --worker validates and reports: it runs no trial, and its report has the
    # form of a one-process run's.
    cmd, env = command("--trials", str(n), "--storage", store, "--heldout-seeds", "100-102",
                       "--out", str(tmp_path / "out"))
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert len(load(tmp_path / "s.journal").get_trials()) == n
    cmd, env = command("--trials", str(n), "--storage", str(tmp_path / "one.db"),
                       "--heldout-seeds", "100-102", "--out", str(tmp_path / "one"))
    one = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert one.returncode == 0, one.stderr
    ours = (tmp_path / "out" / "tuning.md").read_text()
    assert headings(ours) == headings((tmp_path / "one" / "tuning.md").read_text())
    assert "%d trials complete" % sum(t.state.name == "COMPLETE" for t in trials) in ours
    assert "0 failed" in ours


def test_a_worker_killed_mid_trial_is_recovered(tmp_path):
    # Worker A tells the test when its second trial has started and then waits inside it; the
    # test kills it there (kill -9) while worker B runs. The trial stays RUNNING; B (or the run
    # that reports) sees its process gone, marks it failed and runs its configuration again.
    n = 6
    store = tmp_path / "k.journal"
    started = tmp_path / "second-trial"
    child = (
        "import sys, time\n"
        "import xsq.tune as T\n"
        "real, calls = T.evaluate, []\n"
        "def evaluate(*a, **k):\n"
        "    calls.append(1)\n"
        "    if len(calls) == 2:\n"
        "        open(sys.argv[1], 'w').close()\n"
        "        time.sleep(120)\n"
        "    return real(*a, **k)\n"
        "T.evaluate = evaluate\n"
        "sys.exit(T.main(sys.argv[2:]))\n")
    args = ARGS + ["--trials", str(n), "--storage", "journal:%s" % store, "--worker"]
    a = subprocess.Popen([sys.executable, "-c", child, str(started)] + args,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    b = None
    try:
        deadline = time.monotonic() + 120
        while not started.exists() and a.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert started.exists(), "worker A never reached its second trial: %s" % (a.poll(),)
        b = subprocess.Popen([sys.executable, "-m", "xsq.tune"] + args, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        time.sleep(0.5)
        running = [t for t in load(store).get_trials() if t.state.name == "RUNNING"
                   and t.user_attrs["xsq.worker"]["pid"] == a.pid]
        assert len(running) == 1
        killed = running[0]
        a.send_signal(signal.SIGKILL)
        a.communicate(timeout=30)
        out, err = b.communicate(timeout=120)
        assert b.returncode == 0, err
    finally:
        for p in (a, b):
            if p is not None and p.poll() is None:
                p.kill()
                p.communicate()
    # The reporting run completes whatever is missing (nothing, when B saw the kill in time).
    res = T.tune(SPACE, n_trials=n, storage="journal:%s" % store, **TINY)
    trials = res.study.get_trials()
    assert sum(t.state.name in ("COMPLETE", "PRUNED") for t in trials) == n
    assert [t.number for t in trials if t.state.name == "FAIL"] == [killed.number]
    assert sorted(t.number for t in trials) == list(range(n + 1))
    rerun = [t for t in trials if t.user_attrs.get("xsq.rerun_of") == killed.number]
    assert len(rerun) == 1 and rerun[0].params == killed.params
    assert rerun[0].state.name in ("COMPLETE", "PRUNED")
    check_values_are_pure(res.study)


def test_a_killed_single_worker_resumes_to_the_uninterrupted_study(tmp_path):
    # One worker at a time: killed (here: its trial left RUNNING by a process that is gone, as
    # the ask of a killed process leaves it), the next worker gives the uninterrupted study.
    whole = finished(T.tune(SPACE, n_trials=5, storage=str(tmp_path / "whole.db"),
                            **TINY).study)
    store = "journal:%s" % (tmp_path / "cut.journal")
    T.tune(SPACE, n_trials=2, storage=store, worker=True, **TINY)
    study = load(tmp_path / "cut.journal")
    t = study.ask()
    t.set_user_attr("xsq.worker", {"host": T.socket.gethostname(), "pid": 2**22 + 7,
                                   "start": "1", "call": "x", "heartbeat": 30.0})
    T.tune(SPACE, n_trials=5, storage=store, worker=True, **TINY)
    study = load(tmp_path / "cut.journal")
    assert [u.state.name for u in study.get_trials()].count("FAIL") == 1
    assert [(p, v, s) for _, p, v, s in finished(study)] == [(p, v, s) for _, p, v, s in whole]


# ----------------------------------------------------------------------------- liveness and locks

def fake(attrs):
    return types.SimpleNamespace(user_attrs=attrs)


def test_which_running_trials_are_stale():
    host, now = T.socket.gethostname(), time.time()
    me = T._worker_id("live-call", 30.0)
    T._LIVE_CALLS.add("live-call")
    try:
        assert not T._stale(fake({"xsq.worker": me, "xsq.heartbeat": now}), now)
        assert T._stale(fake({"xsq.worker": dict(me, call="ended"), "xsq.heartbeat": now}), now)
    finally:
        T._LIVE_CALLS.discard("live-call")
    assert T._stale(fake({}), now)  # no worker recorded (an older version, or killed at once)
    parent = {"host": host, "pid": os.getppid(), "start": T._process_start(os.getppid()),
              "call": "c", "heartbeat": 30.0}
    assert not T._stale(fake({"xsq.worker": parent, "xsq.heartbeat": now - 3600}), now)
    assert T._stale(fake({"xsq.worker": dict(parent, start="0"), "xsq.heartbeat": now}), now)
    assert T._stale(fake({"xsq.worker": dict(parent, pid=2**22 + 7), "xsq.heartbeat": now}), now)
    # Another host: by the heartbeat alone (4 intervals, 10 s at least).
    other = dict(parent, host="node-that-is-not-this-one", heartbeat=2.0)
    assert not T._stale(fake({"xsq.worker": other, "xsq.heartbeat": now - 9}), now)
    assert T._stale(fake({"xsq.worker": other, "xsq.heartbeat": now - 11}), now)
    other["heartbeat"] = 30.0
    assert not T._stale(fake({"xsq.worker": other, "xsq.heartbeat": now - 100}), now)
    assert T._stale(fake({"xsq.worker": other, "xsq.heartbeat": now - 121}), now)


def test_a_lock_left_by_a_dead_process_is_broken(tmp_path):
    path = str(tmp_path / "s.journal.lock")
    os.symlink("s.journal", path)  # left by a process killed while it held the lock
    lock = T._FileLock(path, grace=0.3)
    t0 = time.monotonic()
    with lock:
        assert os.path.islink(path)
    assert time.monotonic() - t0 >= 0.3 and not os.path.lexists(path)
    old = time.time() - 3600
    os.symlink("s.journal", path)
    os.utime(path, (old, old), follow_symlinks=False)
    t0 = time.monotonic()
    with T._FileLock(path):  # the default grace, 60 s: an hour-old lock is broken at once
        pass
    assert time.monotonic() - t0 < 1 and not os.listdir(str(tmp_path))
    # Exclusive: a second holder waits for the first.
    order = []
    first = T._FileLock(path)
    first.acquire()

    def second():
        with T._FileLock(path):
            order.append("second")

    th = threading.Thread(target=second)
    th.start()
    time.sleep(0.2)
    order.append("first")
    first.release()
    th.join(5)
    assert order == ["first", "second"]


def test_bad_journal_and_worker_input(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not a journal\n")
    with pytest.raises(T.TuningError, match="not an Optuna journal"):
        T.tune(SPACE, n_trials=1, storage="journal:%s" % text, **TINY)
    assert text.read_text() == "not a journal\n"
    with pytest.raises(T.TuningError, match="does not exist"):
        T.tune(SPACE, n_trials=1, storage="journal:%s" % (tmp_path / "no" / "j"), **TINY)
    with pytest.raises(T.TuningError, match="is a folder"):
        T.tune(SPACE, n_trials=1, storage="journal:%s" % tmp_path, **TINY)
    with pytest.raises(T.TuningError, match="a worker needs a storage file"):
        T.tune(SPACE, n_trials=1, worker=True, **TINY)
    with pytest.raises(T.TuningError, match="a worker writes no report"):
        T.tune(SPACE, n_trials=1, worker=True, storage=str(tmp_path / "w.db"),
               out_dir=str(tmp_path / "o"), **TINY)
    with pytest.raises(T.TuningError, match="heartbeat must be a positive"):
        T.tune(SPACE, n_trials=1, heartbeat=0, **TINY)
    assert T.main(ARGS + ["--trials", "1", "--worker", "--out", str(tmp_path / "o"),
                          "--storage", "journal:%s" % (tmp_path / "j")]) == 2
    # A worker on SQLite (processes of one host) works too.
    res = T.tune(SPACE, n_trials=2, worker=True, storage=str(tmp_path / "w.db"), **TINY)
    assert res.settings["trials_run"] == 2


def test_a_trial_taken_as_dead_elsewhere_is_dropped_by_its_worker(tmp_path, monkeypatch):
    # A worker that was silent too long (a stopped process, a heartbeat lost): another process
    # marked its trial failed. When the worker resumes, Optuna refuses its reports; it drops the
    # trial (its configuration runs again) and goes on, without a traceback.
    store = "journal:%s" % (tmp_path / "t.journal")
    real, calls, said = T.evaluate, [], []

    def evaluate(values, *a, **k):
        calls.append(values)
        if len(calls) == 2:
            other = load(tmp_path / "t.journal")
            running = [t for t in other.get_trials() if t.state.name == "RUNNING"]
            other.tell(running[0].number, state=optuna.trial.TrialState.FAIL)
        return real(values, *a, **k)

    monkeypatch.setattr(T, "evaluate", evaluate)
    res = T.tune(SPACE, n_trials=4, storage=store, worker=True, progress=said.append, **TINY)
    assert any("was taken as dead by another process" in m for m in said), said
    trials = res.study.get_trials()
    assert [t.state.name for t in trials].count("FAIL") == 1
    assert sum(t.state.name in ("COMPLETE", "PRUNED") for t in trials) == 4
    failed = [t for t in trials if t.state.name == "FAIL"][0]
    assert [t.user_attrs.get("xsq.rerun_of") for t in trials].count(failed.number) == 1


def test_the_journal_reads_complete_lines_only(tmp_path):
    # A record being written (no newline yet) is left for the next read; a record torn by a
    # writer killed in its middle is closed by the next writer and skipped by every reader.
    path = tmp_path / "j.journal"
    storage = T._journal_file(optuna)(str(path), lock_obj=T._FileLock(str(path) + ".lock"))
    storage.append_logs([{"op_code": 0, "n": 1}, {"op_code": 0, "n": 2}])
    with open(path, "ab") as f:
        f.write(b'{"op_code": 0, "n": 3, "na')  # being written, or torn
    assert [r["n"] for r in storage.read_logs(0)] == [1, 2]
    assert storage.read_logs(2) == []
    storage.append_logs([{"op_code": 0, "n": 4}])
    assert [r["n"] for r in storage.read_logs(2)] == [4]  # the torn line is not a record
    assert storage.read_logs(3) == []
    storage.append_logs([{"op_code": 0, "n": 5}])
    assert [r["n"] for r in storage.read_logs(3)] == [5]
    fresh = T._journal_file(optuna)(str(path), lock_obj=T._FileLock(str(path) + ".lock"))
    assert [r["n"] for r in fresh.read_logs(0)] == [1, 2, 4, 5]
    assert [r["n"] for r in fresh.read_logs(3)] == [5]
    assert b'"na\n{"op_code": 0, "n": 4}\n' in path.read_bytes()
    # A study on a journal with a torn record opens and goes on.
    study = optuna.create_study(storage=T._open_storage(optuna, "journal:%s" % (tmp_path / "s")))
    study.tell(study.ask(), 1.0)
    with open(tmp_path / "s", "ab") as f:
        f.write(b'{"op_code": 4, "worker_id": "x", "trial_id"')
    study = optuna.load_study(study_name=study.study_name,
                              storage=T._open_storage(optuna, "journal:%s" % (tmp_path / "s")))
    study.tell(study.ask(), 2.0)
    again = optuna.load_study(study_name=study.study_name,
                              storage=T._open_storage(optuna, "journal:%s" % (tmp_path / "s")))
    assert [t.value for t in again.get_trials()] == [1.0, 2.0]


def test_the_report_run_waits_for_trials_running_in_live_workers(tmp_path):
    # A worker is inside a trial (it waits there for a file); the run without --worker runs the
    # rest of the budget, then waits for that trial instead of failing it, and validates once
    # the worker has finished it.
    store = tmp_path / "w.journal"
    started, go = tmp_path / "started", tmp_path / "go"
    child = (
        "import os, sys, time\n"
        "import xsq.tune as T\n"
        "real, calls = T.evaluate, []\n"
        "def evaluate(*a, **k):\n"
        "    calls.append(1)\n"
        "    if len(calls) == 1:\n"
        "        open(sys.argv[1], 'w').close()\n"
        "        while not os.path.exists(sys.argv[2]):\n"
        "            time.sleep(0.05)\n"
        "    return real(*a, **k)\n"
        "T.evaluate = evaluate\n"
        "sys.exit(T.main(sys.argv[3:]))\n")
    worker = subprocess.Popen([sys.executable, "-c", child, str(started), str(go)] + ARGS +
                              ["--trials", "3", "--storage", "journal:%s" % store, "--worker"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    said = []

    def progress(message):
        said.append(message)
        if message.startswith("waiting for"):
            go.write_text("")  # the report run waits: let the worker finish its trial

    try:
        deadline = time.monotonic() + 60
        while not started.exists() and worker.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert started.exists(), worker.communicate()
        res = T.tune(SPACE, n_trials=3, storage="journal:%s" % store, progress=progress,
                     **dict(TINY, heldout_seeds=range(100, 102), top=1, compare=()))
        _, err = worker.communicate(timeout=60)
    finally:
        if worker.poll() is None:
            worker.kill()
            worker.communicate()
    assert worker.returncode == 0, err
    assert "waiting for 1 trial(s) running in other processes" in said, said
    trials = res.study.get_trials()
    assert [t.state.name in ("COMPLETE", "PRUNED") for t in trials] == [True] * 3
    assert res.settings["trials_run"] == 2 and len(res.validation) == 2
