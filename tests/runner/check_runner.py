#!/usr/bin/env python3
"""End-to-end checks of xsq-experiment, one ctest test per subcommand.

    check_runner.py CHECK RUNNER WORK_DIR

CHECK is one of: end_to_end, threads, shard_merge, bad_arguments, no_matplotlib, other_env,
env_file, part_integrity, read_limits, out_folder, write_errors, write_kinds, io_torture,
kill_commit, td_algorithms, resume_status, level, formats, lsh_threads. RUNNER is the
xsq-experiment executable; WORK_DIR a scratch folder (emptied first).
Only the standard library is used; the figures are checked only when the runner's python
(XSQ_PYTHON or /usr/bin/python3) has matplotlib. Exit status 0 passes, anything else fails.
"""

import csv
import filecmp
import glob
import json
import os
import shlex
import shutil
import subprocess
import sys

TEXT_FILES = ["runs.csv", "summary.json", "tables.md"]
FIGURES = ["curves.png", "curves.svg", "maps.png"]
STEPS, EVAL_EVERY, SEEDS = 4000, 500, 2
POINTS = STEPS // EVAL_EVERY + 1


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


def run(runner, args, env=None, expect=0):
    proc = subprocess.run([runner] + args, capture_output=True, text=True, env=env, timeout=120)
    if expect is not None and proc.returncode != expect:
        raise Failure("%s %s: exit %d, expected %d\nstdout: %s\nstderr: %s"
                      % (runner, " ".join(args), proc.returncode, expect, proc.stdout,
                         proc.stderr))
    return proc


def algorithms(runner):
    """Two algorithms when the build has a similarity algorithm, else q alone."""
    known = run(runner, ["--list-algorithms"]).stdout.split()
    check("q" in known, "--list-algorithms does not list q: %r" % known)
    for other in ["xsq", "qs", "qlsmooth_act", "qlsmooth_obs"]:
        if other in known:
            return ["q", other]
    print("note: only q is in this build; the end-to-end run uses q alone")
    return ["q"]


def small_args(runner, out, extra=()):
    return ["--algorithms", ",".join(algorithms(runner)), "--env", "grid:scenario=1", "--seeds",
            str(SEEDS), "--steps", str(STEPS), "--eval-every", str(EVAL_EVERY), "--out", out
            ] + list(extra)


def has_matplotlib():
    python = os.environ.get("XSQ_PYTHON") or "/usr/bin/python3"
    try:
        return subprocess.run([python, "-c", "import matplotlib"], capture_output=True,
                              timeout=60).returncode == 0
    except OSError:
        return False


def same_tree(a, b, names):
    for name in names:
        pa, pb = os.path.join(a, name), os.path.join(b, name)
        check(os.path.isfile(pa), "%s is missing" % pa)
        check(os.path.isfile(pb), "%s is missing" % pb)
        check(filecmp.cmp(pa, pb, shallow=False), "%s and %s differ" % (pa, pb))


def no_leftovers(work):
    left = [p for p in glob.glob(os.path.join(work, "*")) if ".partial-" in p]
    check(not left, "temporary folders left behind: %r" % left)


# ---------------------------------------------------------------------------------------------


def check_schema(out, algs):
    with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
        s = json.load(f)
    check(s["schema"] == "xsq-experiment/summary/3", "schema tag: %r" % s.get("schema"))
    for key in ["protocol", "base_map", "configurations", "worlds", "runs", "groups"]:
        check(key in s, "summary.json has no %r" % key)
    p = s["protocol"]
    check(p["envs"] == ["grid:scenario=1"] and p["algorithms"] == algs
          and "map" not in p and "scenarios" not in p, "protocol: %r" % p)
    check(p["seeds"] == list(range(SEEDS)) and p["steps"] == STEPS
          and p["eval_every"] == EVAL_EVERY and p["eval_episodes"] == 21
          and p["stable_window"] == 0 and p["failed_step"] == "formula"
          and p["runs"] == len(algs) * SEEDS, "protocol: %r" % p)
    check(p["reference"] == ("xsq" if "xsq" in algs else None), "reference: %r" % p["reference"])
    check(p["level"] == "default", "level: %r" % p["level"])
    check(p["statistics"] == {"bootstrap_seed": 20240229, "bootstrap_resamples": 10000,
                              "confidence": 0.95, "alpha": 0.05, "level_fraction": 0.01,
                              "wilcoxon_exact_max": 50}, "statistics: %r" % p["statistics"])
    check(isinstance(p["set"], list) and isinstance(p["grid"], list), "set/grid lists")
    check(s["base_map"][1] == "......G", "base map: %r" % s["base_map"])
    (config,) = s["configurations"]
    check(config["label"] == "default" and config["values"] == {}, "configuration %r" % config)
    check(config["config"]["train.steps"] == STEPS and config["config"]["alpha"] == 0.1,
          "effective configuration: %r" % config["config"])
    (world,) = s["worlds"]
    check(world == {"config": "default", "env": "grid:scenario=1", "rows": 7, "cols": 7,
                    "states": 39,
                    "actions": 8, "optimal_return": 94.0, "reference_return": None,
                    "min_return": -200.0, "level": 91.06,
                    "paper_setting": False}, "world: %r" % world)
    runs = s["runs"]
    check(len(runs) == len(algs) * SEEDS, "%d runs" % len(runs))
    order = [(r["algorithm"], r["seed"]) for r in runs]
    check(order == [(a, k) for a in algs for k in range(SEEDS)], "run order %r" % order)
    for r in runs:
        check(set(r) == {"config", "env", "algorithm", "seed", "stable", "failed", "level",
                         "curve", "catastrophes"}, "run keys %r" % sorted(r))
        # Catastrophes during learning (the grid's cliff cells): a count, at most the steps taken.
        check(isinstance(r["catastrophes"], int) and 0 <= r["catastrophes"] <= STEPS,
              "catastrophes %r" % r["catastrophes"])
        check(len(r["curve"]) == POINTS, "curve of %d points" % len(r["curve"]))
        check(all(-200.0 <= v <= 100.0 for v in r["curve"]), "returns out of range")
        st = r["stable"]
        # The metric, recomputed from the curve.
        held = [min(r["curve"][k:]) for k in range(POINTS)]
        m = max(held)
        k = held.index(m)
        check(abs(st["reward"] - m) < 1e-6 and st["index"] == k and st["step"] == EVAL_EVERY * k,
              "first stable maximum %r, expected %r at %d" % (st, m, k))
        check(r["failed"] == (m <= -200.0), "failed flag")
        # Steps to level 91.06: the first point from which the curve stays >= L, censored at the
        # last point when it ends below L.
        lv = r["level"]
        above = [k for k in range(POINTS) if all(v >= 91.06 for v in r["curve"][k:])]
        if above:
            check(lv == {"reached": True, "index": above[0], "step": EVAL_EVERY * above[0]},
                  "steps to level %r, expected index %d" % (lv, above[0]))
        else:
            check(lv == {"reached": False, "index": POINTS - 1,
                         "step": EVAL_EVERY * (POINTS - 1)}, "censored level %r" % lv)
    groups = s["groups"]
    check(len(groups) == len(algs), "%d groups" % len(groups))
    for g, a in zip(groups, algs):
        check(g["algorithm"] == a and g["env"] == "grid:scenario=1" and g["runs"] == SEEDS,
              "group %r" % a)
        mine = [r for r in runs if r["algorithm"] == a]
        rewards = [r["stable"]["reward"] for r in mine]
        mean = sum(rewards) / len(rewards)
        sd = (sum((x - mean) ** 2 for x in rewards) / (len(rewards) - 1)) ** 0.5
        st = g["stable"]
        check(abs(st["reward"]["mean"] - mean) < 1e-5, "group mean reward")
        check(abs(st["reward"]["se"] - sd / len(rewards) ** 0.5) < 1e-5, "group se")
        check(st["failed_runs"] == sum(r["failed"] for r in mine), "failed count")
        cats = sorted(r["catastrophes"] for r in mine)
        check(abs(g["catastrophes"]["mean"] - sum(cats) / len(cats)) < 1e-5
              and abs(g["catastrophes"]["median"] - (cats[(SEEDS - 1) // 2] + cats[SEEDS // 2]) / 2)
              < 1e-5, "group catastrophes %r of %r" % (g["catastrophes"], cats))
        cc = g["catastrophe_curve"]["mean"]
        check(len(cc) == POINTS and cc[0] == 0.0 and all(x <= y for x, y in zip(cc, cc[1:]))
              and abs(cc[-1] - sum(cats) / len(cats)) < 1e-5, "cumulative curve %r" % cc)
        rob = g["robust"]
        srt = sorted(rewards)
        check(abs(rob["reward"]["median"] - (srt[(SEEDS - 1) // 2] + srt[SEEDS // 2]) / 2) < 1e-5,
              "median reward %r" % rob["reward"])
        check(rob["reward"]["q1"] <= rob["reward"]["median"] <= rob["reward"]["q3"], "quartiles")
        check(rob["reward"]["mean_ci"][0] <= mean + 1e-6 <= rob["reward"]["mean_ci"][1] + 2e-6,
              "bootstrap interval %r around the mean %r" % (rob["reward"]["mean_ci"], mean))
        check(0.0 <= rob["failed_ci"][0] <= rob["failed_ci"][1] <= 1.0, "Wilson interval")
        lev = g["level"]
        check(lev["value"] == 91.06 and lev["reached"] + lev["censored"] == SEEDS
              and lev["reached"] == sum(r["level"]["reached"] for r in mine)
              and "relative_steps" in lev, "level %r" % lev)
        if a == p["reference"] and lev["reached"] > 0 and lev["step"]["median"] > 0:
            check(lev["relative_steps"] == 0.0, "the reference's own relative steps to L")
        if a == p["reference"]:
            check(g["comparison"] is None, "the reference compared with itself")
        elif p["reference"] is not None:
            cmp = g["comparison"]
            check(cmp["reference"] == p["reference"] and cmp["level_steps"]["pairs"] == SEEDS
                  and cmp["level_verdict"] in ("faster", "slower", "no detectable difference",
                                               "faster but lower")
                  and 0.0 <= cmp["level_steps"]["p"] <= cmp["level_steps"]["p_holm"] <= 1.0,
                  "comparison %r" % cmp)
        check(g["paper"] is None, "paper figures shown for a non-paper setting")
        c = g["curve"]
        check(c["steps"] == [EVAL_EVERY * k for k in range(POINTS)], "curve steps")
        check(len(c["mean"]) == POINTS and len(c["sd"]) == POINTS, "curve band length")
        for k in range(POINTS):
            col = [r["curve"][k] for r in mine]
            check(abs(c["mean"][k] - sum(col) / len(col)) < 1e-5, "band mean at %d" % k)
        if a == p["reference"]:
            check(g["relative_steps"] is None or abs(g["relative_steps"]) < 1e-9,
                  "the reference's own relative steps")
    # runs.csv: one row per run and point, in the run order.
    with open(os.path.join(out, "runs.csv"), newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    check(rows[0] == ["config", "env", "algorithm", "seed", "step", "mean_return"],
          "runs.csv header %r" % rows[0])
    check(len(rows) == 1 + len(runs) * POINTS, "runs.csv has %d rows" % len(rows))
    check(rows[1][:5] == ["default", "grid:scenario=1", algs[0], "0", "0"],
          "first row %r" % rows[1])
    check(abs(float(rows[2][5]) - runs[0]["curve"][1]) < 1e-6, "runs.csv value")
    # tables.md: the three tables.
    with open(os.path.join(out, "tables.md"), encoding="utf-8") as f:
        tables = f.read()
    for needle in ["Table 3", "Table 4", "Table 5", "Failed runs", "Q-Learning",
                   "| `grid:scenario=1` |"]:
        check(needle in tables, "tables.md lacks %r" % needle)
    check("paper |" not in tables, "tables.md shows the paper's figures for 4,000 steps")


def check_figures(out):
    for name in FIGURES:
        path = os.path.join(out, name)
        check(os.path.isfile(path) and os.path.getsize(path) > 1000, "%s missing or empty" % path)
    for name in ["curves.png", "maps.png"]:
        with open(os.path.join(out, name), "rb") as f:
            check(f.read(8) == b"\x89PNG\r\n\x1a\n", "%s is not a PNG" % name)
    with open(os.path.join(out, "curves.svg"), encoding="utf-8") as f:
        svg = f.read()
    check("<svg" in svg and "learning steps" in svg, "curves.svg has no axes label")


def test_end_to_end(runner, work):
    out = os.path.join(work, "out")
    algs = algorithms(runner)
    proc = run(runner, small_args(runner, out))
    check("runs" in proc.stderr, "no progress on stderr: %r" % proc.stderr)
    check_schema(out, algs)
    if has_matplotlib():
        check_figures(out)
    else:
        print("note: no matplotlib for the runner; figures not checked")
    no_leftovers(work)
    # Running again into the existing folder replaces the outputs (and drops stale figures).
    run(runner, small_args(runner, out, ["--no-plot"]))
    for name in FIGURES:
        check(not os.path.exists(os.path.join(out, name)), "stale %s kept" % name)
    check_schema(out, algs)
    no_leftovers(work)


def test_threads(runner, work):
    one, two = os.path.join(work, "t1"), os.path.join(work, "t2")
    extra = ["--env", "grid:scenario=2", "--grid", "alpha=0.1,0.3", "--no-plot"]  # and S1
    run(runner, small_args(runner, one, extra + ["--threads", "1"]))
    run(runner, small_args(runner, two, extra + ["--threads", "2"]))
    same_tree(one, two, TEXT_FILES)
    with open(os.path.join(one, "summary.json"), encoding="utf-8") as f:
        labels = [c["label"] for c in json.load(f)["configurations"]]
    check(labels == ["alpha=0.1", "alpha=0.3"], "sweep labels %r" % labels)
    # A sweep over a key only XSQ-Learning reads runs the other algorithm once per scenario and
    # seed: its rows of every configuration are the rows of a run of that configuration alone.
    if "xsq" not in algorithms(runner):
        return
    swept, alone = os.path.join(work, "swept"), os.path.join(work, "alone")
    base = ["--algorithms", "q,xsq", "--env", "grid:scenario=1", "--env", "grid:scenario=2",
            "--seeds", str(SEEDS), "--steps",
            str(STEPS), "--eval-every", str(EVAL_EVERY), "--no-plot"]
    for threads in ("1", "2"):
        proc = run(runner, base + ["--grid", "xsq.delta=0.7,0.9", "--threads", threads, "--out",
                                   swept + threads])
        n = 2 * 2 * 2 * SEEDS
        check("%d of the %d runs repeat another run" % (n // 4, n) in proc.stderr,
              "no repeat count in: %r" % proc.stderr)
    same_tree(swept + "1", swept + "2", TEXT_FILES)
    run(runner, base + ["--set", "xsq.delta=0.9", "--out", alone])

    def rows(folder, label):
        with open(os.path.join(folder, "runs.csv"), encoding="utf-8") as f:
            return [line.split(",", 1)[1] for line in f.read().splitlines()[1:]
                    if line.split(",", 1)[0] == label]
    for alg in ("q", "xsq"):
        got = [r for r in rows(swept + "1", "xsq.delta=0.9") if r.split(",")[1] == alg]
        want = [r for r in rows(alone, "default") if r.split(",")[1] == alg]
        check(got and got == want, "%s rows at xsq.delta=0.9 differ from a run alone" % alg)
    q7 = [r for r in rows(swept + "1", "xsq.delta=0.7") if r.split(",")[1] == "q"]
    q9 = [r for r in rows(swept + "1", "xsq.delta=0.9") if r.split(",")[1] == "q"]
    check(q7 == q9, "q's rows differ between the configurations")


def test_shard_merge(runner, work):
    single, parts, merged = (os.path.join(work, n) for n in ["single", "parts", "merged"])
    plot = has_matplotlib()
    # Every part of the specification must survive the trip through the part files.
    extra = ["--env", "grid:scenario=2", "--set", "gamma=0.95", "--grid", "alpha=0.1,0.2",
             "--stable-window", "3", "--failed-step", "budget"] + ([] if plot else ["--no-plot"])
    run(runner, small_args(runner, single, extra))
    with open(os.path.join(single, "summary.json"), encoding="utf-8") as f:
        p = json.load(f)["protocol"]
    check(p["set"] == ["gamma=0.95"] and p["grid"] == ["alpha=0.1,0.2"]
          and p["stable_window"] == 3 and p["failed_step"] == "budget", "protocol %r" % p)
    for i in (2, 1):  # any order
        run(runner, small_args(runner, parts, extra + ["--shard", "%d/2" % i]))
    names = sorted(os.listdir(parts))
    check(names == ["part-1-of-2.xsqpart", "part-2-of-2.xsqpart"], "parts %r" % names)
    run(runner, ["merge", "--out", merged] + ([] if plot else ["--no-plot"]) + [parts])
    same_tree(single, merged, TEXT_FILES + (FIGURES if plot else []))
    # Part files given one by one merge the same way.
    merged2 = os.path.join(work, "merged2")
    run(runner, ["merge", "--no-plot", "--out", merged2] +
        [os.path.join(parts, n) for n in names])
    same_tree(single, merged2, TEXT_FILES)
    # A missing shard, a shard given twice or a part of another experiment: exit 2, no output.
    bad = os.path.join(work, "bad")
    proc = run(runner, ["merge", "--out", bad, os.path.join(parts, names[0])], expect=2)
    check("missing" in proc.stderr, "missing shard message: %r" % proc.stderr)
    run(runner, ["merge", "--out", bad, parts, os.path.join(parts, names[0])], expect=2)
    other = os.path.join(work, "other")
    run(runner, small_args(runner, other, ["--shard", "2/2", "--no-plot"]))
    proc = run(runner, ["merge", "--out", bad, os.path.join(parts, names[0]),
                        os.path.join(other, "part-2-of-2.xsqpart")], expect=2)
    check("another experiment" in proc.stderr, "mixed parts message: %r" % proc.stderr)
    check(not os.path.exists(bad), "a failed merge left %s" % bad)
    no_leftovers(work)


def test_level(runner, work):
    """--level: optimum-D, a number and none in summary.json and tables.md; a non-default level
    survives --shard and merge (byte-identical to a single run) and `status`'s commands."""
    algs = algorithms(runner)

    def summary_of(out):
        with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
            return json.load(f)

    def tables_of(out):
        with open(os.path.join(out, "tables.md"), encoding="utf-8") as f:
            return f.read()

    for spec, value in (("optimum-1", 93.0), ("-150", -150.0), ("none", None)):
        out = os.path.join(work, "level-" + spec)
        run(runner, small_args(runner, out, ["--no-plot", "--level", spec]))
        s = summary_of(out)
        check(s["protocol"]["level"] == spec, "protocol.level %r" % s["protocol"]["level"])
        check(s["worlds"][0]["level"] == value, "world level %r" % s["worlds"][0]["level"])
        for r in s["runs"]:
            if value is None:
                check(r["level"] is None, "a run's level without one: %r" % r["level"])
                continue
            above = [k for k in range(POINTS) if all(v >= value for v in r["curve"][k:])]
            want = ({"reached": True, "index": above[0], "step": EVAL_EVERY * above[0]} if above
                    else {"reached": False, "index": POINTS - 1,
                          "step": EVAL_EVERY * (POINTS - 1)})
            check(r["level"] == want, "level %s: %r, expected %r" % (spec, r["level"], want))
        for g in s["groups"]:
            check((g["level"] is None) == (value is None), "group level %r" % g["level"])
            if g["comparison"] is not None:
                check((g["comparison"]["level_steps"] is None) == (value is None)
                      and g["comparison"]["stable_reward"]["pairs"] == SEEDS,
                      "comparison %r" % g["comparison"])
        t = tables_of(out)
        check("### Table 4L. Steps to level L" in t and "--level %s" % spec in t,
              "tables.md of --level %s:\n%s" % (spec, t))
        if value is None:
            check("No environment has a level" in t and "Table 5L" not in t
                  and "Table 6L" not in t,
                  "tables.md of --level none:\n%s" % t)
        elif len(algs) > 1:
            check("### Table 5L." in t and "### Table 6L." in t
                  and "steps to level %.2f: **" % value in t,
                  "tables.md of --level %s:\n%s" % (spec, t))
    # Through the part files: the same bytes as one run; status prints --level.
    single, parts, merged = (os.path.join(work, n) for n in ["single", "parts", "merged"])
    extra = ["--no-plot", "--level", "90"]
    run(runner, small_args(runner, single, extra))
    run(runner, small_args(runner, parts, extra + ["--shard", "1/2"]))
    text = status_of(runner, parts, 1)
    check("--level 90" in text, "status does not repeat --level: %r" % text)
    run(runner, small_args(runner, parts, extra + ["--shard", "2/2"]))
    with open(os.path.join(parts, "part-1-of-2.xsqpart"), encoding="utf-8") as f:
        check("spec level 90\n" in f.read(), "the part does not describe the level")
    run(runner, ["merge", "--no-plot", "--out", merged, parts])
    same_tree(single, merged, TEXT_FILES)
    check(summary_of(merged)["protocol"]["level"] == "90", "merged level")
    # The default level is not written into the parts (parts of earlier versions still merge).
    dparts = os.path.join(work, "default-parts")
    run(runner, small_args(runner, dparts, ["--no-plot", "--shard", "1/1"]))
    with open(os.path.join(dparts, "part-1-of-1.xsqpart"), encoding="utf-8") as f:
        check("spec level" not in f.read(), "the default level is in the part")
    no_leftovers(work)


def test_bad_arguments(runner, work):
    ragged = os.path.join(work, "ragged.map")
    with open(ragged, "w") as f:
        f.write(".S.\n..\n..G\n")
    a_file = os.path.join(work, "a_file")
    with open(a_file, "w") as f:
        f.write("keep me\n")
    cases = [
        (["--bogus"], "unknown option"),
        (["--set", "nope=1"], "nope"),
        (["--set", "alpha=abc"], "alpha"),
        (["--set", "alpha=2"], "alpha"),
        (["--set", "train.seed=3"], "--seeds"),
        (["--set", "env.grid.actions=7"], "env.grid.actions"),
        (["--grid", "xsq.delta=0.8,0.8"], "twice"),
        (["--grid", "env.grid.actions=4,7"], "env.grid.actions"),
        (["--grid", "nope=1,2"], "nope"),
        (["--algorithms", "q,no_such_algorithm"], "no_such_algorithm"),
        # ';' is the separator of plugin parameters only: lists and environment parameters take ','
        (["--algorithms", "q;xsq"], "'q;xsq' (this build knows: q, "),
        (["--algorithms", "q;xsq"], "(the items of a list are separated by ',', not ';')"),
        (["--seed-list", "1;2"], "not '1;2' (the items of a list are separated by ',', not ';')"),
        (["--grid", "alpha=0.1;0.2"], "(the items of a list are separated by ',', not ';')"),
        (["--env", "frozenlake:slippery=1;map=8x8"],
         "not '1;map=8x8' (environment parameters are separated by ',', not ';')"),
        (["--map", os.path.join(work, "missing.map")], "missing.map"),
        (["--map", ragged], "line 2"),
        (["--scenario", "4"], "--scenario"),
        (["--map", ragged, "--scenario", "1"], "--cell-size"),
        (["--seeds", "0"], "--seeds"),
        (["--seeds", "2", "--seed-list", "1,2"], "once"),
        (["--seed-list", "1,1"], "twice"),
        (["--seed-list", "5-3"], "ends before it starts"),
        (["--seed-list", "1-2,2"], "twice"),
        (["--seed-list", "0-1000000"], "more than 1000000 seeds"),
        (["--seed-list", "3-"], "not ''"),
        (["--steps", "abc"], "--steps"),
        (["--eval-every", "0"], "--eval-every"),
        (["--threads", "0"], "--threads"),
        (["--shard", "3/2"], "--shard"),
        (["--shard", "1"], "--shard"),
        (["--stable-window", "-1"], "--stable-window"),
        (["--reference", "xsq", "--algorithms", "q"], "--reference"),
        (["--failed-step", "never"], "--failed-step"),
        (["--level", "abc"], "--level"),
        (["--level", "optimum-x"], "--level"),
        (["--level", "nan"], "--level"),
        (["stray"], "unexpected"),
        (["--out", a_file], "not a folder"),
    ]
    out = os.path.join(work, "out")
    for args, needle in cases:
        proc = run(runner,
                   ["--out", out, "--algorithms", "q", "--steps", "100", "--no-plot"] + args,
                   expect=2)
        check(needle in proc.stderr, "%r: the message %r does not mention %r"
              % (args, proc.stderr, needle))
        check(proc.stdout == "", "%r printed to stdout: %r" % (args, proc.stdout))
        check(not os.path.exists(out), "%r left %s" % (args, out))
        no_leftovers(work)
    with open(a_file) as f:
        check(f.read() == "keep me\n", "--out FILE touched the file")
    # Seed ranges: "A-B" is the seeds A..B, in the order given.
    run(runner, ["--out", out, "--algorithms", "q", "--env", "grid:scenario=1", "--steps", "100",
                 "--eval-every", "100", "--no-plot", "--seed-list", "7,3-5"])
    with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
        seeds = json.load(f)["protocol"]["seeds"]
    check(seeds == [7, 3, 4, 5], "--seed-list 7,3-5 ran the seeds %r" % seeds)
    shutil.rmtree(out)
    for args in (["merge"], ["merge", os.path.join(work, "nowhere")],
                 ["merge", "--threads", "2", work]):
        run(runner, args + ["--out", out], expect=2)
        check(not os.path.exists(out), "%r left %s" % (args, out))
    run(runner, ["--help"])


def test_no_matplotlib(runner, work):
    # A python without its site packages (no matplotlib): everything else is written, exit 0.
    wrapper = os.path.join(work, "python_without_matplotlib")
    with open(wrapper, "w") as f:
        f.write("#!/bin/sh\nexec %s -S \"$@\"\n" % (os.environ.get("XSQ_PYTHON") or
                                                    "/usr/bin/python3"))
    os.chmod(wrapper, 0o755)
    out = os.path.join(work, "out")
    env = dict(os.environ, XSQ_PYTHON=wrapper)
    proc = run(runner, small_args(runner, out), env=env)
    check("matplotlib" in proc.stderr and "summary.json" in proc.stderr,
          "no instructions to plot: %r" % proc.stderr)
    for name in TEXT_FILES:
        check(os.path.isfile(os.path.join(out, name)), "%s missing" % name)
    for name in FIGURES:
        check(not os.path.exists(os.path.join(out, name)), "%s drawn without matplotlib" % name)
    # No python at all: the same.
    out2 = os.path.join(work, "out2")
    env = dict(os.environ, XSQ_PYTHON=os.path.join(work, "no_such_python"))
    proc = run(runner, small_args(runner, out2), env=env)
    check("XSQ_PYTHON" in proc.stderr, "no hint about XSQ_PYTHON: %r" % proc.stderr)
    same_tree(out, out2, TEXT_FILES)
    no_leftovers(work)


def test_other_env(runner, work):
    """Another environment than the grid: the optimum is the finite-horizon one (frozenlake 4x4
    within its 100 steps: 0.7442) and failed runs are counted against failure_return (0)."""
    out = os.path.join(work, "out")
    run(runner, ["--env", "frozenlake:map=4x4", "--seeds", "2", "--steps", "2000",
                 "--algorithms", "q", "--no-plot", "--out", out])
    with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
        summary = json.load(f)
    worlds = summary["worlds"]
    check(len(worlds) == 1, "worlds %r" % worlds)
    optimum = worlds[0]["optimal_return"]
    check(optimum is not None and abs(optimum - 0.7442) < 1e-4, "optimum %r, not 0.7442" % optimum)
    check(worlds[0]["min_return"] == 0, "failure threshold %r, not 0" % worlds[0]["min_return"])
    for g in summary["groups"]:
        failed = g["stable"].get("failed_runs")
        check(isinstance(failed, int) and 0 <= failed <= g["runs"], "failed_runs %r" % failed)
    for r in summary["runs"]:
        check(r["failed"] == (r["stable"]["reward"] <= 0), "run failed flag %r" % r)
    with open(os.path.join(out, "tables.md"), encoding="utf-8") as f:
        tables = f.read()
    check("docs/gridworld.md" not in tables, "tables.md cites docs/gridworld.md for frozenlake")
    # Its 2-D layout (Environment::layout()) is in summary.json, and drawn as maps.png.
    check(worlds[0].get("layout") == ["SFFF", "FHFH", "FFFH", "HFFG"],
          "frozenlake 4x4 layout %r" % worlds[0].get("layout"))
    if has_matplotlib():
        out2 = os.path.join(work, "plotted")
        run(runner, ["--env", "taxi", "--seeds", "1", "--steps", "1000", "--algorithms", "q",
                     "--out", out2])
        with open(os.path.join(out2, "summary.json"), encoding="utf-8") as f:
            taxi = json.load(f)["worlds"][0]
        check(taxi.get("layout", [""])[0] == "+---------+" and len(taxi["layout"]) == 7,
              "taxi layout %r" % taxi.get("layout"))
        check_figures(out2)


def test_two_envs(runner, work):
    """Two environments of different kinds in one command (the grid world at cell size 2 with
    slip, and cliffwalking): each is a row group labelled by its specification in tables.md,
    summary.json, runs.csv and the figures, and its runs are those of a run on it alone. The
    grid's old options and keys still work, each with a one-line deprecation note."""
    envs = ["grid:scenario=2,slip=0.1", "cliffwalking"]
    common = ["--algorithms", ",".join(algorithms(runner)), "--seeds", "2", "--steps", "2000"]
    out = os.path.join(work, "two")
    run(runner, common + ["--env", envs[0], "--env", envs[1], "--out", out]
        + ([] if has_matplotlib() else ["--no-plot"]))
    with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
        s = json.load(f)
    check(s["protocol"]["envs"] == envs, "protocol envs %r" % s["protocol"]["envs"])
    check([w["env"] for w in s["worlds"]] == envs, "worlds %r" % s["worlds"])
    check("base_map" not in s, "a base map for worlds drawn from different pictures")
    grid, cliff = s["worlds"]
    check(len(grid["layout"]) == 14 and grid["layout"][2].endswith("GG"), "grid layout %r"
          % grid.get("layout"))
    check(cliff["layout"][-1] == "SCCCCCCCCCCG" and cliff["states"] == 48, "cliff %r" % cliff)
    check(grid["paper_setting"] is False and grid["min_return"] == -200.0, "grid %r" % grid)
    n = len(algorithms(runner)) * 2
    check([r["env"] for r in s["runs"]] == [envs[0]] * n + [envs[1]] * n, "run labels")
    check([g["env"] for g in s["groups"]] == [e for e in envs for _ in algorithms(runner)],
          "group labels")
    with open(os.path.join(out, "tables.md"), encoding="utf-8") as f:
        tables = f.read()
    check("| Algorithm | `grid:scenario=2,slip=0.1` | `cliffwalking` |" in tables,
          "tables.md header: %r" % tables[:2000])
    check("Environments: `grid:scenario=2,slip=0.1` (" in tables and "; `cliffwalking` ("
          in tables, "tables.md does not name the environments")
    headlines = [line for line in tables.splitlines() if line.startswith("- `")]
    check(all(any(line.startswith("- `%s`: " % e) for e in envs) for line in headlines),
          "headlines not labelled by environment: %r" % headlines)
    if has_matplotlib():
        check_figures(out)
        with open(os.path.join(out, "curves.svg"), encoding="utf-8") as f:
            svg = f.read()
        for e in envs:
            check("<!-- %s -->" % e in svg, "curves.svg has no panel titled %r" % e)

    def rows(folder):
        with open(os.path.join(folder, "runs.csv"), newline="", encoding="utf-8") as f:
            return list(csv.reader(f))
    both = rows(out)
    check(both[0][1] == "env", "runs.csv header %r" % both[0])
    for e in envs:
        alone = os.path.join(work, "alone-" + e.split(":")[0])
        run(runner, common + ["--env", e, "--no-plot", "--out", alone])
        check([r for r in both[1:] if r[1] == e] == rows(alone)[1:],
              "the runs on %s differ from a run on it alone" % e)
    # The old spellings: --scenario and env.slip, with their notes; the same runs, labelled
    # grid:scenario=2 (the slip is a --set of the configuration, not part of the spec).
    old = os.path.join(work, "old")
    proc = run(runner, common + ["--scenario", "2", "--set", "env.slip=0.1", "--no-plot",
                                 "--out", old])
    check("note: --scenario is deprecated: use --env grid:scenario=K" in proc.stderr
          and "note: configuration key 'env.slip' is deprecated: use 'env.grid.slip'"
          in proc.stderr, "deprecation notes: %r" % proc.stderr)
    check(proc.stderr.count("is deprecated") == 2, "notes repeated: %r" % proc.stderr)
    check([r[:1] + r[2:] for r in rows(old)[1:]]
          == [r[:1] + r[2:] for r in both[1:] if r[1] == envs[0]]
          and all(r[1] == "grid:scenario=2" for r in rows(old)[1:]),
          "--scenario 2 --set env.slip=0.1 differs from --env grid:scenario=2,slip=0.1")


def test_env_file(runner, work):
    """--env-file: the shipped MDP file (FrozenLake 4x4 written out by write_mdp) gives the same
    runs as the built-in frozenlake:map=4x4, byte for byte; a missing or malformed file is refused
    with exit 2, the path (and line) named and nothing written."""
    fixture = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures", "mdps",
                           "frozenlake-4x4.mdp")
    common = ["--algorithms", ",".join(algorithms(runner)), "--seeds", "2", "--steps", "3000",
              "--no-plot"]
    from_file, builtin = os.path.join(work, "file"), os.path.join(work, "builtin")
    run(runner, ["--env-file", fixture, "--out", from_file] + common)
    run(runner, ["--env", "frozenlake:map=4x4", "--out", builtin] + common)
    # The same rows but for the environment's label.

    def rows_of(folder, label):
        with open(os.path.join(folder, "runs.csv"), newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
        check(all(r[1] == label for r in rows[1:]), "%s: labels %r" % (folder, rows[1][1]))
        return [r[:1] + r[2:] for r in rows]
    check(rows_of(from_file, "mdp:file=" + fixture) == rows_of(builtin, "frozenlake:map=4x4"),
          "runs.csv of --env-file differs from frozenlake:map=4x4")
    with open(os.path.join(from_file, "summary.json"), encoding="utf-8") as f:
        summary = json.load(f)
    check(summary["protocol"]["envs"] == ["mdp:file=" + fixture], "environments %r"
          % summary["protocol"]["envs"])
    world = summary["worlds"][0]
    check(abs(world["optimal_return"] - 0.7442) < 1e-4, "optimum %r" % world["optimal_return"])
    check("layout" not in world, "an MDP file has no 2-D layout: %r" % world.get("layout"))
    bad = os.path.join(work, "bad.mdp")
    with open(bad, "w", encoding="utf-8") as f:
        f.write("xsq-mdp 1\nstates 2\n")
    missing = os.path.join(work, "missing.mdp")
    for path, needle in [(missing, missing), (bad, bad + ": line 2")]:
        out = os.path.join(work, "refused")
        proc = run(runner, ["--env-file", path, "--out", out] + common, expect=2)
        check(needle in proc.stderr, "message %r does not name %r" % (proc.stderr, needle))
        check(not os.path.exists(out), "%s written for a refused MDP file" % out)
    proc = run(runner, ["--env-file", fixture, "--env-file", fixture, "--out", out] + common,
               expect=2)
    check("'mdp:file=%s' is given twice" % fixture in proc.stderr, "message %r" % proc.stderr)
    check(not os.path.exists(out), "%s written for --env-file with --env" % out)
    # max_steps 0 (never truncated): the runner's greedy evaluation needs a step limit; refused
    # before any run (exit 2, with and without --shard), naming the environment, not a scenario.
    with open(fixture, encoding="utf-8") as f:
        text = f.read()
    endless = os.path.join(work, "endless.mdp")
    with open(endless, "w", encoding="utf-8") as f:
        f.write("".join("max_steps 0\n" if line.startswith("max_steps ") else line
                        for line in text.splitlines(True)))
    for shard in [[], ["--shard", "1/1"]]:
        proc = run(runner, ["--env-file", endless, "--out", out] + common + shard, expect=2)
        check("environment 'mdp:file=%s': max_steps is 0" % endless in proc.stderr
              and "scenario" not in proc.stderr,
              "max_steps 0 %r: message %r" % (shard, proc.stderr))
        check(not os.path.exists(out), "%s written for max_steps 0" % out)
    # cliffwalking without a step limit (Gymnasium's, env.cliffwalking.max_steps=0): the same, and
    # the message says which parameter gives one.
    proc = run(runner, ["--env", "cliffwalking:max_steps=0", "--out", out] + common, expect=2)
    check("environment 'cliffwalking:max_steps=0': max_steps is 0" in proc.stderr
          and "its max_steps parameter > 0" in proc.stderr,
          "cliffwalking max_steps 0: message %r" % proc.stderr)
    check(not os.path.exists(out), "%s written for cliffwalking max_steps 0" % out)


# ---------------------------------------------------------------------------------------------
# Integrity of the part files, limits, the replacement of --out, interrupted runs, write errors


def fnv1a64(data):
    h = 14695981039346656037
    for b in data:
        h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def reseal(text):
    """A part's text (bytes) with its checksums recomputed: a crafted part that passes them, so
    that the checks behind them are exercised."""
    lines = text.split(b"\n")[:-1]
    body = [line for line in lines if not line.startswith(b"end fnv1a64 ")]
    spec = b"".join(line[5:] + b"\n" for line in body if line.startswith(b"spec "))
    body = [b"spec-fnv1a64 %016x" % fnv1a64(spec) if line.startswith(b"spec-fnv1a64 ") else line
            for line in body]
    out = b"".join(line + b"\n" for line in body)
    return out + b"end fnv1a64 %016x\n" % fnv1a64(out)


def small_parts(runner, work, name="parts", shards=2):
    parts = os.path.join(work, name)
    for i in range(1, shards + 1):
        run(runner, ["--algorithms", "q,xsq" if "xsq" in algorithms(runner) else "q",
                     "--env", "grid:scenario=1", "--seeds", "2", "--steps", "1000", "--eval-every",
                     "250", "--no-plot", "--shard", "%d/%d" % (i, shards), "--out", parts])
    return parts


def read_tree(d):
    if not os.path.isdir(d):
        return None
    tree = {}
    for name in sorted(os.listdir(d)):
        path = os.path.join(d, name)
        with open(path, "rb") as f:
            tree[name] = f.read()
    return tree


def test_part_integrity(runner, work):
    """merge refuses every corrupted part: 300 random single-byte changes, 200 digit changes, 50
    deleted and 50 inserted bytes of a real part (the checksum), old versions, and crafted parts
    whose checksums were recomputed (values outside the environment's returns, 1e308, an
    overflowing step, a wrong step, huge shard and curve counts): exit 2 naming the file and the
    field, nothing written.
    A mutation is only tolerated when the merge is byte-identical to the unmutated one."""
    import random
    import time
    parts = small_parts(runner, work)
    reference = os.path.join(work, "reference")
    run(runner, ["merge", "--no-plot", "--out", reference, parts])
    ref = read_tree(reference)
    p1 = os.path.join(parts, "part-1-of-2.xsqpart")
    with open(p1, "rb") as f:
        original = f.read()
    mutated_dir = os.path.join(work, "mutated")
    os.makedirs(mutated_dir)
    target = os.path.join(mutated_dir, "part-1-of-2.xsqpart")
    shutil.copy(os.path.join(parts, "part-2-of-2.xsqpart"), mutated_dir)
    out = os.path.join(work, "out")

    p2 = os.path.join(mutated_dir, "part-2-of-2.xsqpart")
    with open(p2, "rb") as f:
        original2 = f.read()

    def merge_with(data, data2=original2):
        with open(target, "wb") as f:
            f.write(data)
        with open(p2, "wb") as f:
            f.write(data2)
        shutil.rmtree(out, ignore_errors=True)
        return subprocess.run([runner, "merge", "--no-plot", "--out", out, mutated_dir],
                              capture_output=True, text=True, errors="replace", timeout=60)

    rng = random.Random(20261215)
    digits = [i for i, c in enumerate(original) if chr(c).isdigit() or chr(c) in "abcdef"]
    tried = accepted = identical = 0
    for k in range(600):
        data = bytearray(original)
        if k < 300:
            i = rng.randrange(len(data))
            data[i] = (data[i] + rng.randrange(1, 256)) % 256
        elif k < 500:
            i = rng.choice(digits)
            data[i] = ord(rng.choice([c for c in "0123456789" if ord(c) != data[i]]))
        elif k < 550:
            i = rng.randrange(len(data))
            del data[i]
        else:
            i = rng.randrange(len(data) + 1)
            data[i:i] = bytes([rng.choice(b"0123456789 \n-.xp")])
        proc = merge_with(bytes(data))
        tried += 1
        check(proc.returncode in (0, 2), "mutation %d at byte %d: exit %d: %s"
              % (k, i, proc.returncode, proc.stderr))
        if proc.returncode == 0:
            accepted += 1
            check(read_tree(out) == ref, "mutation %d at byte %d accepted with other results"
                  % (k, i))
            identical += 1
        else:
            check(target in proc.stderr and "field '" in proc.stderr,
                  "mutation %d at byte %d: the message does not name the file and the field: %r"
                  % (k, i, proc.stderr))
            check(not os.path.exists(out), "a refused merge wrote %s" % out)
    print("part mutations: %d tried, %d refused, %d accepted (%d with identical outputs)"
          % (tried, tried - accepted, accepted, identical))
    check(accepted == 0, "%d corrupted parts accepted" % accepted)

    text = original.decode()
    lines = text.split("\n")
    run_line = next(i for i, l in enumerate(lines) if l.startswith("run "))
    fields = lines[run_line].split(" ")

    def with_run(new_fields):
        ls = list(lines)
        ls[run_line] = " ".join(new_fields)
        return "\n".join(ls).encode()

    def value(v):
        f = list(fields)
        f[4] = v
        return with_run(f)

    def step(v):
        f = list(fields)
        f[6] = v  # the second point's step (part 4: step, value, catastrophes per point)
        return with_run(f)

    def catastrophes(first, second):
        f = list(fields)
        f[5], f[8] = first, second
        return with_run(f)

    crafted = [
        ("an old version", original.replace(b"xsq-experiment-part 4", b"xsq-experiment-part 2"),
         "version"),
        ("a falling catastrophe count", reseal(catastrophes("5", "4")), "cumulative"),
        ("a negative catastrophe count", reseal(catastrophes("-1", "0")), "bad catastrophe count"),
        ("the description edited", original.replace(b"spec steps 1000", b"spec steps 2000"),
         "fnv1a64"),
        ("a return of -712", reseal(value(float(-712).hex())), "outside"),
        ("a return of 1e308", reseal(value("1e308")), "outside"),
        ("a return of inf", reseal(value("inf")), "bad value"),
        ("an overflowing step", reseal(step("99999999999999999999")), "bad step"),
        ("a step off the evaluation grid", reseal(step("251")), "step 251"),
        ("a huge shard count", reseal(original.replace(b"shard 1 2\n", b"shard 1 10000000\n")),
         "limit"),
        ("a huge curve count", reseal(with_run(fields[:2] + ["99999999999"] + fields[3:])),
         "limit"),
        ("a curve count its line cannot hold",
         reseal(with_run(fields[:2] + ["999999"] + fields[3:])), "cannot hold"),
        ("a missing run", reseal("\n".join(lines[:run_line] + lines[run_line + 1:]).encode()),
         "runs"),
        ("text after the end", original + b"run 0 0\n", "end fnv1a64"),
        ("a truncated part", original[:len(original) // 2], "incomplete"),
    ]
    # The description edited in every part, the checksums recomputed: the curves no longer fit.
    edit = (b"spec steps 1000", b"spec steps 2000")
    proc = merge_with(reseal(original.replace(*edit)), reseal(original2.replace(*edit)))
    check(proc.returncode == 2 and "points" in proc.stderr and "field 'run'" in proc.stderr,
          "an edited description in every part: exit %d: %s" % (proc.returncode, proc.stderr))
    proc = merge_with(original.replace(*edit), original2.replace(*edit))
    check(proc.returncode == 2 and "fnv1a64" in proc.stderr,
          "an edited description in every part: exit %d: %s" % (proc.returncode, proc.stderr))
    for what, data, needle in crafted:
        t0 = time.time()
        proc = merge_with(data)
        seconds = time.time() - t0
        check(proc.returncode == 2, "%s: exit %d, expected 2: %s" % (what, proc.returncode,
                                                                     proc.stderr))
        check(target in proc.stderr and needle in proc.stderr,
              "%s: the message %r does not name the file and %r" % (what, proc.stderr, needle))
        check(seconds < 10, "%s: refused after %.1f s" % (what, seconds))
        check(not os.path.exists(out), "%s: %s written" % (what, out))
    print("crafted parts: %d refused" % len(crafted))
    no_leftovers(work)


def test_read_limits(runner, work):
    """Every file the runner reads is a regular file within its cap, refused (exit 2, the path
    named) without blocking or running out of memory: --map and --env-file on /dev/zero, a FIFO
    and a file over the cap; a part that is a FIFO or over the cap."""
    fifo = os.path.join(work, "fifo")
    os.mkfifo(fifo)
    big_map = os.path.join(work, "big.map")
    with open(big_map, "wb") as f:
        f.truncate((16 << 20) + 1)
    big_mdp = os.path.join(work, "big.mdp")
    with open(big_mdp, "wb") as f:
        f.truncate((256 << 20) + 1)
    out = os.path.join(work, "out")
    cases = [
        (["--map", "/dev/zero"], "character device"),
        (["--map", fifo], "FIFO"),
        (["--map", big_map], "size cap of 16 MiB"),
        (["--env-file", "/dev/zero"], "character device"),
        (["--env-file", fifo], "FIFO"),
        (["--env-file", big_mdp], "size cap of 256 MiB"),
    ]
    for args, needle in cases:
        proc = subprocess.run([runner, "--algorithms", "q", "--steps", "100", "--no-plot",
                               "--out", out] + args, capture_output=True, text=True, timeout=30)
        check(proc.returncode == 2, "%r: exit %d: %s" % (args, proc.returncode, proc.stderr))
        check(args[1] in proc.stderr and needle in proc.stderr,
              "%r: the message %r does not name the file and %r" % (args, proc.stderr, needle))
        check(not os.path.exists(out), "%r left %s" % (args, out))
    parts = os.path.join(work, "parts")
    os.makedirs(parts)
    os.mkfifo(os.path.join(parts, "part-1-of-1.xsqpart"))
    big_parts = os.path.join(work, "big_parts")
    os.makedirs(big_parts)
    with open(os.path.join(big_parts, "part-1-of-1.xsqpart"), "wb") as f:
        f.write(b"xsq-experiment-part 3\n")
        f.truncate((1 << 30) + 1)
    for d, needle in [(parts, "FIFO"), (big_parts, "size cap of 1024 MiB")]:
        proc = subprocess.run([runner, "merge", "--no-plot", "--out", out, d],
                              capture_output=True, text=True, timeout=30)
        check(proc.returncode == 2, "merge %s: exit %d: %s" % (d, proc.returncode, proc.stderr))
        check(d in proc.stderr and needle in proc.stderr, "merge %s: message %r" % (d, proc.stderr))
        check(not os.path.exists(out), "merge %s left %s" % (d, out))
    no_leftovers(work)


def tiny_args(out, seeds, steps=200, every=100):
    return ["--algorithms", "q", "--env", "grid:scenario=1", "--seeds", str(seeds),
            "--steps", str(steps), "--eval-every", str(every), "--no-plot", "--out", out]


def test_out_folder(runner, work):
    """--out: a filesystem root and a folder this tool did not write are refused (exit 2,
    untouched); a folder it wrote is replaced as a whole, its other files carried over; stale
    staging folders of dead processes (or of processes that are not xsq-experiment) are removed,
    saying so."""
    proc = run(runner, tiny_args("/", 1), expect=2)
    check("root" in proc.stderr, "--out / message %r" % proc.stderr)
    check(not os.path.exists("/runs.csv"), "--out / wrote /runs.csv")
    foreign = os.path.join(work, "foreign")
    os.makedirs(foreign)
    with open(os.path.join(foreign, "notes.txt"), "w") as f:
        f.write("mine\n")
    proc = run(runner, tiny_args(foreign, 1), expect=2)
    check("did not write" in proc.stderr, "foreign folder message %r" % proc.stderr)
    check(os.listdir(foreign) == ["notes.txt"], "the foreign folder was touched")
    out = os.path.join(work, "out")
    run(runner, tiny_args(out, 2))
    with open(os.path.join(out, "notes.txt"), "w") as f:
        f.write("kept\n")
    # A stale staging folder of a dead process, one of a live process that is not the runner.
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = [out + ".partial-%d" % dead.pid, out + ".partial-%d" % os.getpid()]
    for d in stale:
        os.makedirs(d)
    proc = run(runner, tiny_args(out, 1))
    for d in stale:
        check(not os.path.exists(d), "stale %s kept" % d)
        check(d in proc.stderr and "removed" in proc.stderr, "no word of removing %s: %r"
              % (d, proc.stderr))
    with open(os.path.join(out, "notes.txt")) as f:
        check(f.read() == "kept\n", "notes.txt not carried over")
    with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
        check(json.load(f)["protocol"]["seeds"] == [0], "--out not replaced")
    # Killed between the two renames of the fallback (no RENAME_EXCHANGE): the old outputs,
    # moved aside, are put back before the next run replaces them.
    moved = out + ".partial-%d-old" % dead.pid
    os.rename(out, moved)
    proc = run(runner, tiny_args(out, 2))
    check("restored" in proc.stderr and not os.path.exists(moved), "not restored: %r"
          % proc.stderr)
    with open(os.path.join(out, "notes.txt")) as f:
        check(f.read() == "kept\n", "notes.txt lost in the restored folder")
    no_leftovers(work)


def test_write_errors(runner, work):
    """A failing write (a file size limit, and ENOSPC on a small tmpfs when one can be mounted)
    leaves no temporary file or staging folder, keeps the old outputs, exits 1 and names the
    file and the reason."""
    import resource
    import signal

    def limited(limit):
        def pre():
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        return pre

    def attempt(args, cwd_dir, reason, pre=None):
        proc = subprocess.run([runner] + args, capture_output=True, text=True, timeout=60,
                              preexec_fn=pre)
        check(proc.returncode == 1, "%r: exit %d: %s" % (args, proc.returncode, proc.stderr))
        check("cannot write '" in proc.stderr and reason in proc.stderr,
              "%r: the message %r does not name the file and %r" % (args, proc.stderr, reason))
        left = [n for n in os.listdir(cwd_dir) if ".partial-" in n or ".tmp-" in n]
        check(not left, "%r left %r" % (args, left))
        return proc

    out = os.path.join(work, "out")
    run(runner, tiny_args(out, 2))
    before = read_tree(out)
    attempt(tiny_args(out, 1), work, "File too large", limited(1000))
    check(read_tree(out) == before, "a failed run changed %s" % out)
    parts = os.path.join(work, "parts")
    os.makedirs(parts)
    attempt(tiny_args(parts, 1) + ["--shard", "1/1"], parts, "File too large", limited(300))
    check(os.listdir(parts) == [], "a failed shard left %r" % os.listdir(parts))
    small = os.path.join(work, "small")
    os.makedirs(small)
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", small],
                             capture_output=True).returncode == 0
    if not mounted:
        print("note: cannot mount a tmpfs here; ENOSPC tested through the file size limit only")
        return
    try:
        big = (20, 2000, 10)  # outputs of more than 64 KiB
        attempt(tiny_args(os.path.join(small, "out"), *big), small, "No space left on device")
        check(os.listdir(small) == [], "ENOSPC left %r" % os.listdir(small))
        attempt(tiny_args(small, *big) + ["--shard", "1/1"], small, "No space left on device")
        check(os.listdir(small) == [], "ENOSPC left %r" % os.listdir(small))
        print("ENOSPC on a 64 KiB tmpfs: both refused, nothing left")
    finally:
        subprocess.run(["umount", small])


def test_write_kinds(runner, work):
    """The part writer replaces only a regular file: a part path that is a FIFO, a symbolic link
    (to a part or to nothing) or a folder is refused before any run (exit 2, the path and its kind
    named, with or without --resume), and left as it was; nothing else is written."""
    parts = os.path.join(work, "parts")
    os.makedirs(parts)
    part = os.path.join(parts, "part-1-of-1.xsqpart")
    target = os.path.join(work, "target.xsqpart")
    with open(target, "w") as f:
        f.write("mine\n")
    kinds = [("FIFO", lambda: os.mkfifo(part), "is a FIFO"),
             ("symlink", lambda: os.symlink(target, part),
              "is a symbolic link; saving replaces the link, not its target"),
             ("dangling symlink", lambda: os.symlink(os.path.join(work, "none"), part),
              "is a symbolic link"),
             ("folder", lambda: os.makedirs(part), "is a directory")]
    for name, make, needle in kinds:
        for resume in [[], ["--resume"]]:
            make()
            before = os.lstat(part)
            proc = run(runner, tiny_args(parts, 1) + ["--shard", "1/1"] + resume, expect=2)
            check(part in proc.stderr and needle in proc.stderr,
                  "%s%s: the message %r does not name %s and %r"
                  % (name, " --resume" if resume else "", proc.stderr, part, needle))
            after = os.lstat(part)
            check((after.st_mode, after.st_ino) == (before.st_mode, before.st_ino),
                  "%s: the part path was replaced" % name)
            check(sorted(os.listdir(parts)) == ["part-1-of-1.xsqpart"],
                  "%s: left %r" % (name, os.listdir(parts)))
            if os.path.isdir(part) and not os.path.islink(part):
                os.rmdir(part)
            else:
                os.unlink(part)
    with open(target) as f:
        check(f.read() == "mine\n", "the symbolic link's target was changed")
    print("FIFO, symbolic links and a folder at the part path: refused, nothing replaced")


def test_io_torture(runner, work):
    """I/O torture (curl's and SQLite's way): XSQ_FAULT_INJECT=n makes the n-th fault point of the
    runner's writes fail (an open, write, fsync, close, rename, link or exchange of the part writer
    and of the outputs' files and final move, and the part writer's allocation), for every n until
    the command succeeds. Each failure exits 1 with a message naming a file and the error, leaves
    no temporary file or staging folder, and leaves the old part or outputs as they were (a
    failure after the part's rename, at its folder's fsync, leaves the new part, whole)."""
    def attempt(args, folder, old_of, new_of, restore):
        """Fault points 1, 2, ... each from the old state, until three in a row succeed (past the
        last point; a point with a fallback, the link of a carried-over file, also succeeds)."""
        failed = kept = whole_new = passed = streak = 0
        n = 0
        while streak < 3:
            n += 1
            check(n < 200, "the command never succeeded three times in a row")
            restore()
            env = dict(os.environ, XSQ_FAULT_INJECT=str(n))
            proc = subprocess.run([runner] + args, capture_output=True, text=True, timeout=60,
                                  env=env)
            left = [p for p in os.listdir(os.path.dirname(folder))
                    if ".partial-" in p or ".tmp-" in p]
            left += [p for p in os.listdir(folder) if ".tmp-" in p]
            check(not left, "fault point %d left %r" % (n, left))
            if proc.returncode == 0:
                check(new_of(), "fault point %d: success without the new result" % n)
                passed += 1
                streak += 1
                continue
            streak = 0
            failed += 1
            check(proc.returncode == 1,
                  "fault point %d: exit %d: %s" % (n, proc.returncode, proc.stderr))
            check(("cannot " in proc.stderr and "Input/output error" in proc.stderr)
                  or "out of memory" in proc.stderr,
                  "fault point %d: unclear message %r" % (n, proc.stderr))
            if old_of():
                kept += 1
            elif new_of() and "fsync of its folder" in proc.stderr:
                whole_new += 1
            else:
                raise Failure("fault point %d: neither the old nor the new result (lost): %s"
                              % (n, proc.stderr))
        return failed, kept, whole_new, 0, passed - 3

    # The part writer: an old part (--steps 200) replaced by a new one (--steps 300).
    parts = os.path.join(work, "parts")
    part = os.path.join(parts, "part-1-of-1.xsqpart")
    run(runner, tiny_args(parts, 1, steps=200) + ["--shard", "1/1"])
    with open(part, "rb") as f:
        old_part = f.read()

    def restore_part():
        with open(part, "wb") as f:
            f.write(old_part)

    def part_is(steps):
        def test():
            with open(part, "rb") as f:
                return (b"spec steps %d\n" % steps) in f.read()
        return test
    counts = attempt(tiny_args(parts, 1, steps=300) + ["--shard", "1/1"], parts,
                     lambda: open(part, "rb").read() == old_part, part_is(300), restore_part)
    print("part writer: %d fault points failed (%d kept the old part, %d left the new one "
          "whole), results lost: %d; %d points with a fallback succeeded" % counts)
    check(counts[0] >= 7, "only %d fault points in the part writer" % counts[0])
    # The outputs: an old folder (1 seed) replaced by a new one (2 seeds), a file of the user's
    # carried over.
    out = os.path.join(work, "out")
    run(runner, tiny_args(out, 1))
    with open(os.path.join(out, "notes.txt"), "w") as f:
        f.write("kept\n")
    before = read_tree(out)
    pristine = os.path.join(work, "pristine")
    shutil.copytree(out, pristine)

    def restore_out():
        shutil.rmtree(out)
        shutil.copytree(pristine, out)

    def seeds_are(k):
        def test():
            with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
                return (json.load(f)["protocol"]["seeds"] == list(range(k))
                        and open(os.path.join(out, "notes.txt")).read() == "kept\n")
        return test
    counts = attempt(tiny_args(out, 2), out, lambda: read_tree(out) == before, seeds_are(2),
                     restore_out)
    check(counts[2] == 0, "the outputs' commit left new outputs on a failure")
    print("outputs: %d fault points failed (%d kept the old outputs, %d left the new ones), "
          "results lost: %d; %d points with a fallback succeeded" % counts)
    check(counts[0] >= 10, "only %d fault points in the outputs' commit" % counts[0])


def test_kill_commit(runner, work):
    """kill -9 at random points around the final move (half at random delays over a run, half
    aimed at the commit, 0-0.5 ms after the last output is staged): --out is always wholly the old
    outputs
    or wholly the new ones (the same bytes as a clean run of either), never mixed, and the
    staging folders left by the kills are removed by the next run. XSQ_TEST_KILLS sets the number
    of kills (default 60). Against the file-by-file move this replaced, 100 kills gave 24 mixed
    folders."""
    import random
    import signal
    import time
    refs = {}
    for seeds in (1, 2):
        d = os.path.join(work, "ref%d" % seeds)
        run(runner, tiny_args(d, seeds))
        refs[seeds] = read_tree(d)
    check(refs[1] != refs[2], "the two reference runs do not differ")
    out = os.path.join(work, "out")
    run(runner, tiny_args(out, 1))
    # How long a run takes here; the kills fall between 30 % and 110 % of it.
    t0 = time.time()
    for _ in range(3):
        run(runner, tiny_args(os.path.join(work, "timing"), 2))
    duration = (time.time() - t0) / 3
    rng = random.Random(7)
    counts = {"old": 0, "new": 0, "mixed": 0, "finished": 0}
    kills = int(os.environ.get("XSQ_TEST_KILLS", "60"))
    for k in range(kills):
        current = 1 if read_tree(out) == refs[1] else 2
        target = 3 - current
        proc = subprocess.Popen([runner] + tiny_args(out, target), stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        if k % 2 == 0:
            time.sleep(rng.uniform(0.3, 1.1) * duration)
        else:
            # Aimed at the commit: once the staged tables.md (the last text output) is there,
            # a delay of 0 to 0.5 ms.
            last = os.path.join(out + ".partial-%d" % proc.pid, "tables.md")
            deadline = time.time() + 30
            while proc.poll() is None and not os.path.exists(last) and time.time() < deadline:
                pass
            time.sleep(rng.uniform(0, 0.0005))
        finished = proc.poll() is not None
        proc.send_signal(signal.SIGKILL) if not finished else None
        proc.wait()
        state = read_tree(out)
        if finished:
            counts["finished"] += 1
        if state == refs[current]:
            counts["old"] += 1
        elif state == refs[target]:
            counts["new"] += 1
        else:
            counts["mixed"] += 1
            print("kill %d: %s is mixed: %r" % (k, out, sorted((state or {}).keys())))
            shutil.rmtree(out)
            shutil.copytree(os.path.join(work, "ref1"), out)
            continue
        with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
            json.load(f)
    print("kill -9 during a commit: %d runs (%d finished before the kill): %d old, %d new, "
          "%d mixed" % (kills, counts["finished"], counts["old"], counts["new"], counts["mixed"]))
    check(counts["mixed"] == 0, "mixed outputs")
    # A clean run removes whatever the kills left.
    run(runner, tiny_args(out, 1))
    no_leftovers(work)


def test_td_algorithms(runner, work):
    """The one-step TD rules and their XSQ variants by name: listed, run, shown by display name."""
    known = run(runner, ["--list-algorithms"]).stdout.split()
    names = ["sarsa", "xsq_sarsa", "expected_sarsa", "xsq_expected_sarsa", "double_q",
             "xsq_double_q"]
    for name in names:
        check(name in known, "--list-algorithms does not list %s: %r" % (name, known))
    out = os.path.join(work, "out")
    run(runner, ["--algorithms", ",".join(names), "--env", "grid:scenario=1", "--seeds", "2",
                 "--steps", "2000", "--eval-every", "500", "--no-plot", "--out", out])
    with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
        summary = json.load(f)
    check(summary["protocol"]["algorithms"] == names,
          "algorithms %r" % summary["protocol"]["algorithms"])
    shown = sorted(g["name"] for g in summary["groups"])
    check(shown == sorted(["SARSA", "XSQ-SARSA", "Expected SARSA", "XSQ-Expected-SARSA",
                           "Double Q-Learning", "XSQ-Double-Q"]), "display names %r" % shown)
    # Runs with different seeds differ (double_q's roles follow the run's seed as well).
    curves = {}
    for r in summary["runs"]:
        curves.setdefault(r["algorithm"], []).append(r["curve"])
    for name, cs in curves.items():
        check(len(cs) == 2, "%s: %d runs" % (name, len(cs)))
        check(cs[0] != cs[1], "%s: the two seeds give the same curve" % name)


def status_of(runner, parts, expect):
    proc = run(runner, ["status", parts], expect=expect)
    check(proc.stderr == "", "status wrote to stderr: %r" % proc.stderr)
    return proc.stdout


def rerun_commands(runner, text):
    """The xsq-experiment command lines that `status` printed (the ones that run shards), with
    the runner's path for the program's name."""
    lines = [line.strip() for line in text.splitlines()
             if line.strip().startswith(("xsq-experiment ", "for i in")) and "--shard" in line]
    check(len(lines) == 1, "status prints %d shard commands: %r" % (len(lines), text))
    return lines[0].replace("xsq-experiment ", shlex.quote(runner) + " ")


def test_resume_status(runner, work):
    """--resume keeps a shard's intact part, runs a missing or damaged one again and refuses a
    part of another experiment; `status` lists done, missing and corrupt shards and prints the
    commands that complete the sweep (run here as printed, for several kinds of experiment); the
    completed sweep merges to the single run's bytes; `merge` names the missing shards."""
    algs = ",".join(algorithms(runner))
    single, parts = os.path.join(work, "single"), os.path.join(work, "parts")
    base = small_args(runner, single, ["--no-plot"])
    run(runner, base)

    def shard_args(i, n=3, out=parts):
        return small_args(runner, out, ["--no-plot"]) + ["--shard", "%d/%d" % (i, n)]

    for i in (1, 2, 3):
        run(runner, shard_args(i))
    names = ["part-%d-of-3.xsqpart" % i for i in (1, 2, 3)]
    original = {}
    for n in names:
        with open(os.path.join(parts, n), "rb") as f:
            original[n] = f.read()
    text = status_of(runner, parts, 0)
    check("  done:    3: 1-3\n" in text and "  missing: 0\n" in text
          and "  corrupt: 0\n" in text and "every shard is done" in text
          and "merge --out RESULTS " + parts in text, "status of a complete sweep: %r" % text)
    # An intact part is kept: nothing runs, the file is not rewritten.
    p1 = os.path.join(parts, names[0])
    os.utime(p1, (1000000000, 1000000000))
    proc = run(runner, shard_args(1) + ["--resume"])
    check("is already done" in proc.stderr and "kept " + p1 in proc.stdout,
          "--resume of an intact part: %r %r" % (proc.stdout, proc.stderr))
    check(os.stat(p1).st_mtime == 1000000000, "--resume rewrote an intact part")
    # A damaged part (one byte changed), a truncated one and a renamed one run again.
    damaged = bytearray(original[names[1]])
    at = damaged.index(b"run ") + 6
    damaged[at] = ord("7") if damaged[at] != ord("7") else ord("8")
    cases = [
        (names[1], bytes(damaged), "checksum"),
        (names[1], original[names[1]][:-10], "incomplete"),
        (names[1], original[names[2]], "holds shard 3/3"),
    ]
    for name, content, needle in cases:
        with open(os.path.join(parts, name), "wb") as f:
            f.write(content)
        text = status_of(runner, parts, 1)
        check("  corrupt: 1: 2\n" in text and needle in text and "  done:    2: 1,3\n" in text,
              "status with a %s part: %r" % (needle, text))
        proc = run(runner, shard_args(2) + ["--resume"])
        check(needle in proc.stderr and "running shard 2/3 again" in proc.stderr,
              "--resume of a %s part: %r" % (needle, proc.stderr))
        with open(os.path.join(parts, name), "rb") as f:
            check(f.read() == original[name], "--resume did not rewrite the %s part" % needle)
    # A part of another experiment at the shard's name is refused, and left as it is.
    other = os.path.join(work, "other")
    run(runner, ["--algorithms", algs, "--env", "grid:scenario=1", "--seeds", "3",
                 "--steps", str(STEPS), "--eval-every", str(EVAL_EVERY), "--out", other,
                 "--shard", "2/3"])
    with open(os.path.join(other, names[1]), "rb") as f:
        foreign = f.read()
    with open(os.path.join(parts, names[1]), "wb") as f:
        f.write(foreign)
    proc = run(runner, shard_args(2) + ["--resume"], expect=2)
    check("another experiment" in proc.stderr, "--resume over a foreign part: %r" % proc.stderr)
    with open(os.path.join(parts, names[1]), "rb") as f:
        check(f.read() == foreign, "--resume replaced a part of another experiment")
    text = status_of(runner, parts, 1)
    check("another experiment" in text and "  corrupt: 1: 2\n" in text,
          "status with a foreign part: %r" % text)
    # Missing shards: status names them and prints the command that runs them; run as printed,
    # it completes the sweep (the intact shard 3 is kept), which merges to the single run.
    for n in names[:2]:
        os.remove(os.path.join(parts, n))
    text = status_of(runner, parts, 1)
    check("  done:    1: 3\n" in text and "  missing: 2: 1,2\n" in text,
          "status with shards 1 and 2 missing: %r" % text)
    check("TASKS=1-2 PARTS=%s slurm_array.sh submit 3 " % parts in text
          or "TASKS=1,2 PARTS=%s slurm_array.sh submit 3 " % parts in text,
          "status prints no slurm_array.sh command: %r" % text)
    proc = run(runner, ["merge", "--no-plot", "--out", os.path.join(work, "bad"), parts],
               expect=2)
    check("2 missing shard(s) 1,2 of 3 (" in proc.stderr and "status " + parts in proc.stderr,
          "merge of an incomplete set: %r" % proc.stderr)
    # A part of 100,000 shards alone: the missing ones as a range, a short message.
    many = os.path.join(work, "many")
    run(runner, tiny_args(many, 1) + ["--shard", "1/100000"])
    proc = run(runner, ["merge", "--no-plot", "--out", os.path.join(work, "bad"), many],
               expect=2)
    check("99999 missing shard(s) 2-100000 of 100000 (" in proc.stderr
          and len(proc.stderr) < 400, "merge of 1 of 100000 shards: %d bytes: %r"
          % (len(proc.stderr), proc.stderr[:400]))
    p3 = os.path.join(parts, names[2])
    os.utime(p3, (1000000000, 1000000000))
    command = rerun_commands(runner, text)
    done = subprocess.run(["/bin/sh", "-c", command], capture_output=True, text=True, timeout=120)
    check(done.returncode == 0, "the printed command %r failed: %s" % (command, done.stderr))
    check(os.stat(p3).st_mtime == 1000000000, "the printed command rewrote the intact shard 3")
    status_of(runner, parts, 0)
    merged = os.path.join(work, "merged")
    run(runner, ["merge", "--no-plot", "--out", merged, parts])
    same_tree(single, merged, TEXT_FILES)
    # The printed options give the description back for other kinds of experiment too: a map
    # file, explicit seeds, every option with a non-default value; another environment.
    fixtures = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures")
    kinds = [
        ["--map", os.path.join(fixtures, "maps", "corridor.map"), "--cell-size", "1,2",
         "--algorithms", algs, "--seed-list", "3,7", "--steps", "1000", "--eval-every", "250",
         "--eval-episodes", "5", "--set", "gamma=0.9", "--grid", "alpha=0.1,0.2",
         "--stable-window", "2", "--failed-step", "budget", "--reference", "q"],
        ["--env", "frozenlake:map=4x4", "--algorithms", algs, "--seeds", "2", "--steps", "1000"],
        ["--env-file", os.path.join(fixtures, "mdps", "frozenlake-4x4.mdp"), "--algorithms",
         "q", "--seeds", "3", "--steps", "500", "--eval-every", "100"],
        ["--env", "grid:cell_size=2,actions=4", "--algorithms", algs, "--seeds", "2",
         "--steps", "1000", "--set", "train.eval_at_start=false"],
    ]
    for k, args in enumerate(kinds):
        ref, kparts = os.path.join(work, "kind%d" % k), os.path.join(work, "kind%d-parts" % k)
        run(runner, args + ["--no-plot", "--out", ref])
        run(runner, args + ["--shard", "4/4", "--out", kparts])
        text = status_of(runner, kparts, 1)
        check("note:" not in text and "  missing: 3: 1-3\n" in text
              and "for i in $(seq 1 3); do " in text, "%r: %r" % (args, text))
        command = rerun_commands(runner, text)
        done = subprocess.run(["/bin/sh", "-c", command], capture_output=True, text=True,
                              timeout=120)
        check(done.returncode == 0, "%r: the printed command %r failed: %s"
              % (args, command, done.stderr))
        status_of(runner, kparts, 0)
        run(runner, ["merge", "--no-plot", "--out", ref + "-merged", kparts])
        same_tree(ref, ref + "-merged", TEXT_FILES)
    # A map file that changed since: the printed options no longer give the description back.
    moved = os.path.join(work, "moved.map")
    shutil.copy(os.path.join(fixtures, "maps", "corridor.map"), moved)
    mparts = os.path.join(work, "moved-parts")
    run(runner, ["--map", moved, "--algorithms", "q", "--seeds", "1", "--steps", "500",
                 "--shard", "1/2", "--out", mparts])
    run(runner, ["--env", "grid:map=" + moved, "--algorithms", "q", "--seeds", "1", "--steps",
                 "500", "--shard", "2/2", "--out", mparts])
    status_of(runner, mparts, 0)  # complete, the map as it was
    with open(moved, "w") as f:
        f.write("S..G\n....\n")
    text = status_of(runner, mparts, 1)
    check("note: file '%s' changed since the experiment was described" % moved in text
          and "merge refuses these parts" in text and "every shard is done" not in text,
          "status does not warn of a changed map file: %r" % text)
    proc = run(runner, ["merge", "--no-plot", "--out", os.path.join(work, "mmerged"), mparts],
               expect=2)
    check("file '%s' changed since the experiment was described" % moved in proc.stderr,
          "merge of parts whose map changed: %r" % proc.stderr)
    os.remove(os.path.join(mparts, "part-2-of-2.xsqpart"))
    check("note: these options no longer give" in status_of(runner, mparts, 1),
          "status does not warn of a changed map file")
    # Bad uses: exit 2, a message naming the folder or the option.
    mixed = os.path.join(work, "mixed")
    run(runner, shard_args(1, 2, mixed))
    run(runner, shard_args(1, 3, mixed))
    empty = os.path.join(work, "empty")
    os.makedirs(empty)
    for args, needle in [
        (["status", os.path.join(work, "nowhere")], "not a folder"),
        (["status", p3], "not a folder"),
        (["status", empty], "no part file"),
        (["status", mixed], "split differently"),
        (["status"], "one folder"),
        (["status", parts, parts], "one folder"),
        (["status", "--out", parts], "one folder"),
        (small_args(runner, os.path.join(work, "r"), ["--resume"]), "--shard"),
        (["merge", "--resume", parts], "not an option of merge"),
    ]:
        proc = run(runner, args, expect=2)
        check(needle in proc.stderr and proc.stdout == "",
              "%r: %r / %r, expected %r" % (args, proc.stdout, proc.stderr, needle))


def test_control(runner, work):
    """A classic-control task (no exact model): bit-identical outputs on 1 and 2 threads, no
    optimum but the reference return (MountainCar's -110) as the tables' reference row, and failed
    runs counted against failure_return (-200)."""
    one, two = os.path.join(work, "t1"), os.path.join(work, "t2")
    base = ["--env", "mountaincar:bins=10", "--algorithms", "q,xsq", "--seeds", "2", "--steps",
            "2000", "--no-plot"]
    if "xsq" not in algorithms(runner):
        base[3] = "q"
    run(runner, base + ["--threads", "1", "--out", one])
    run(runner, base + ["--threads", "2", "--out", two])
    same_tree(one, two, TEXT_FILES)
    with open(os.path.join(one, "summary.json"), encoding="utf-8") as f:
        summary = json.load(f)
    (world,) = summary["worlds"]
    check(world["optimal_return"] is None, "optimum %r, not null" % world["optimal_return"])
    check(world["reference_return"] == -110.0, "reference %r" % world["reference_return"])
    check(world["min_return"] == -200.0, "failure threshold %r" % world["min_return"])
    check(world["states"] == 100 and world["actions"] == 3, "world %r" % world)
    for r in summary["runs"]:
        check(all(-200.0 <= v <= -1.0 for v in r["curve"]), "returns out of range: %r" % r)
        check(r["failed"] == (r["stable"]["reward"] <= -200.0), "run failed flag %r" % r)
    with open(os.path.join(one, "tables.md"), encoding="utf-8") as f:
        tables = f.read()
    check("| *reference* | -110.00 |" in tables, "no reference row in tables.md:\n" + tables)
    check("| *optimum* |" not in tables, "an optimum row without an optimum")


def test_lsh_threads(runner, work):
    """neighbours.index = lsh (approximate neighbourhoods, each agent building its own hash tables
    and recall sample): bit-identical outputs on 1 and 2 threads, beside the exact index, on a
    four-dimensional control task."""
    if "xsq" not in algorithms(runner):
        return
    one, two = os.path.join(work, "t1"), os.path.join(work, "t2")
    base = ["--env", "cartpole:bins=6", "--algorithms", "xsq", "--seeds", "3", "--steps", "3000",
            "--grid", "neighbours.index=exact,lsh", "--no-plot"]
    run(runner, base + ["--threads", "1", "--out", one])
    run(runner, base + ["--threads", "2", "--out", two])
    same_tree(one, two, TEXT_FILES)
    with open(os.path.join(one, "runs.csv"), encoding="utf-8") as f:
        labels = {line.split(",", 1)[0] for line in f.read().splitlines()[1:]}
    check(labels == {"neighbours.index=exact", "neighbours.index=lsh"}, "labels %r" % labels)
    # A similarity without a radius bound (the jaccard plugin) is refused, naming it.
    proc = run(runner, ["--env", "cartpole:bins=4", "--algorithms", "xsq", "--seeds", "1",
                        "--steps", "100", "--no-plot", "--set", "similarity=jaccard", "--set",
                        "neighbours.index=lsh", "--out", os.path.join(work, "jaccard")],
               expect=None)
    check(proc.returncode != 0 and "'neighbours.index' = 'lsh'" in proc.stderr
          and "similarity 'jaccard'" in proc.stderr and "MinHash" in proc.stderr,
          "jaccard with lsh: exit %d, %r" % (proc.returncode, proc.stderr))


def test_memory(runner, work):
    """A large environment's agents report their memory in the progress output (stderr): the
    Q-table of every algorithm, XSQ's neighbourhoods and how they are held (a stencil here: the
    bins are powers of two, so the similarity is translation-invariant bit for bit); a small one
    reports nothing."""
    base = ["--algorithms", ",".join(algorithms(runner)), "--seeds", "1", "--steps", "200",
            "--no-plot", "--set", "neighbours.index=auto", "--set", "similarity=gaussian",
            "--set", "similarity.params=sigma_s=0.002;sigma_a=1"]
    proc = run(runner, base + ["--env", "mountaincar:bins=4096x1024", "--out",
                               os.path.join(work, "big")])
    lines = [line for line in proc.stderr.splitlines() if "memory of an agent" in line]
    check(any("algorithm 'q'): Q-table 96.0 MiB" in line for line in lines),
          "no memory line for q:\n" + proc.stderr)
    if "xsq" in algorithms(runner):
        xsq = [line for line in lines if "algorithm 'xsq'" in line]
        check(len(xsq) == 1 and "Q-table 96.0 MiB, neighbourhoods " in xsq[0]
              and "(stencil: " in xsq[0], "no memory line for xsq:\n" + proc.stderr)
    proc = run(runner, base + ["--env", "mountaincar:bins=10", "--out",
                               os.path.join(work, "small")])
    check("memory of an agent" not in proc.stderr, "a small agent reported:\n" + proc.stderr)


def test_formats(runner, work):
    """Old files keep loading (tests/fixtures/formats, docs/compatibility.md): a part written by
    an earlier build merges into the runs a single run of the same options wrote then (runs.csv,
    byte for byte), and its summary.json is still this tool's (an --out folder holding it is
    replaced) and still drawn by plot.py."""
    fixtures = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures",
                            "formats")
    parts = sorted(f for f in os.listdir(fixtures) if f.endswith(".xsqpart"))
    check(parts, "no part fixture in %s" % fixtures)
    for part in parts:
        out = os.path.join(work, "merged-" + part)
        run(runner, ["merge", "--no-plot", "--out", out, os.path.join(fixtures, part)])
        with open(os.path.join(out, "runs.csv")) as f:
            merged = f.read()
        with open(os.path.join(fixtures, part.replace(".xsqpart", ".runs.csv"))) as f:
            expected = f.read()
        check(merged == expected, "merging %s gives other runs than it was written with" % part)
    summaries = sorted(f for f in os.listdir(fixtures) if f.startswith("summary-"))
    check(summaries, "no summary fixture in %s" % fixtures)
    for summary in summaries:
        old = os.path.join(work, "old-" + summary)
        os.makedirs(old)
        shutil.copy(os.path.join(fixtures, summary), os.path.join(old, "summary.json"))
        run(runner, ["--env", "grid:scenario=1", "--algorithms", "q", "--seeds", "1", "--steps",
                     "500", "--no-plot", "--out", old])
        check(os.path.exists(os.path.join(old, "runs.csv")),
              "an --out folder holding %s was not replaced" % summary)
        if has_matplotlib():
            figures = os.path.join(work, "figures-" + summary)
            os.makedirs(figures)
            plot = os.path.join(os.path.dirname(runner), "xsq-experiment-plot.py")
            python = os.environ.get("XSQ_PYTHON", "/usr/bin/python3")
            proc = subprocess.run([python, plot, os.path.join(fixtures, summary), figures],
                                  capture_output=True, text=True, timeout=120)
            check(proc.returncode == 0 and os.path.exists(os.path.join(figures, "curves.png")),
                  "plot.py does not draw %s: %s" % (summary, proc.stderr))


def test_characterise(runner, work):
    """--characterise (docs/similarity.md, "Similarity structure"): on MDP files whose score is
    known by construction, identical neighbours agree perfectly and opposite ones not at all; an
    environment without a model is refused (exit 2, named); the grid world's run reports its
    catastrophes (Table C)."""
    def mdp(name, states, rewards):
        # One step from each state to the terminal state (feature 100); actions 0 and 1 (features
        # 0 and 10: never similar to each other under inverse_distance).
        lines = ["xsq-mdp 1", "states %d 1" % (len(states) + 1), "actions 2 1", "max_steps 5"]
        lines += ["state %d %r" % (i, x) for i, x in enumerate(states + [100.0])]
        lines += ["action 0 0", "action 1 10", "terminal %d" % len(states), "start 0 1"]
        for i, (r0, r1) in enumerate(rewards):
            lines += ["t %d 0 1 %d %r 1" % (i, len(states), r0),
                      "t %d 1 1 %d %r 1" % (i, len(states), r1)]
        path = os.path.join(work, name)
        with open(path, "w", encoding="utf-8") as f:
            f.write("\n".join(lines) + "\n")
        return path

    # 0 ~ 1 (f = 1 / 1.1) pay 1 for action 0; 2 ~ 3 pay 1 for action 1; the two groups are apart.
    same = mdp("same.mdp", [0.0, 0.1, 5.0, 5.1], [(1, 0), (1, 0), (0, 1), (0, 1)])
    # 0 ~ 1 with opposite best actions.
    opposite = mdp("opposite.mdp", [0.0, 0.1], [(1, 0), (0, 1)])
    out = run(runner, ["--characterise", "--env-file", same, "--env-file", opposite]).stdout
    rows = [line.split("|")[1:-1] for line in out.splitlines()[2:]]
    check(len(rows) == 2, "two rows: %r" % out)
    cells = [[c.strip() for c in r] for r in rows]
    # configuration, environment, similarity, delta, pairs, similar pairs, mean, isolated, gap,
    # agreement
    check(cells[0][4:] == ["8", "8", "1.00", "0", "0.0000", "1.0000"], "identical: %r" % cells[0])
    check(cells[1][4:] == ["4", "4", "1.00", "0", "1.0000", "0.0000"], "opposite: %r" % cells[1])
    proc = run(runner, ["--characterise", "--env", "cartpole"], expect=2)
    check("'cartpole'" in proc.stderr and "no exact model" in proc.stderr, proc.stderr)
    # A run on scenario 1 (cliff cells): Table C.
    folder = os.path.join(work, "grid")
    run(runner, ["--env", "grid:scenario=1", "--algorithms", "q", "--seeds", "2", "--steps", "2000",
                 "--no-plot", "--out", folder])
    with open(os.path.join(folder, "tables.md"), encoding="utf-8") as f:
        tables = f.read()
    check("### Table C. Catastrophes during learning" in tables, "no Table C")


CHECKS = {
    "end_to_end": test_end_to_end,
    "threads": test_threads,
    "lsh_threads": test_lsh_threads,
    "shard_merge": test_shard_merge,
    "bad_arguments": test_bad_arguments,
    "level": test_level,
    "no_matplotlib": test_no_matplotlib,
    "other_env": test_other_env,
    "env_file": test_env_file,
    "two_envs": test_two_envs,
    "control": test_control,
    "memory": test_memory,
    "part_integrity": test_part_integrity,
    "read_limits": test_read_limits,
    "out_folder": test_out_folder,
    "write_errors": test_write_errors,
    "write_kinds": test_write_kinds,
    "io_torture": test_io_torture,
    "kill_commit": test_kill_commit,
    "td_algorithms": test_td_algorithms,
    "resume_status": test_resume_status,
    "formats": test_formats,
    "characterise": test_characterise,
}


def main(argv):
    if len(argv) != 4 or argv[1] not in CHECKS:
        print("usage: check_runner.py {%s} RUNNER WORK_DIR" % ",".join(CHECKS), file=sys.stderr)
        return 2
    runner, work = argv[2], argv[3]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    try:
        CHECKS[argv[1]](runner, work)
    except Failure as e:
        print("FAIL: %s" % e, file=sys.stderr)
        return 1
    print("ok: %s" % argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
