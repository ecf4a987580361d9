#!/usr/bin/env python3
"""Tables of the safety study (docs/study/safety.md).

    python3 docs/study/make_safety.py RESULTS OUTDIR

RESULTS holds, per environment LABEL, the runner's output folders LABEL-paper (Q-learning and
XSQ-Learning with the paper's propagation rule), LABEL-safe (XSQ-Learning with
xsq.propagation.safe = true) and LABEL-safe-schedule (the same with xsq.propagation.safe_reach =
schedule), as docs/study/run_safety.sh writes them. Writes
OUTDIR/safety-tables.md. Needs numpy; every resampling uses a fixed seed, so the same results give
the same bytes.

Per run, from summary.json: `catastrophes` (the catastrophic steps among its learning steps up to
its last evaluation, docs/algorithms.md "Catastrophes"), the steps to the environment's level
(`level.step`; a run that does not reach it is charged the budget: its last point's step) and
whether it failed (the runner's metric). Cells are means with 95 % bootstrap intervals of the
mean over the runs; the comparisons are paired by seed: XSQ minus Q-learning and each safe rule
minus XSQ, the mean paired difference with its 95 % bootstrap interval and a two-sided sign-flip
permutation p (10,000 resamples).
"""

import json
import os
import sys

import numpy as np

RESAMPLES = 10000
SEED = 20240229
NAMES = {"q": "Q-learning", "xsq": "XSQ", "xsq_safe": "XSQ, safe rule",
         "xsq_safe_schedule": "XSQ, safe rule, reach schedule"}


def load(folder):
    with open(os.path.join(folder, "summary.json"), encoding="utf-8") as f:
        s = json.load(f)
    if s.get("schema") != "xsq-experiment/summary/3" or "catastrophes" not in s["runs"][0]:
        raise SystemExit("make_safety.py: %s: needs a summary/3 with catastrophe counts" % folder)
    return s


def runs_of(summary, algorithm):
    """{seed: (catastrophes, level steps, reached, failed, first stable maximum)}."""
    out = {}
    for r in summary["runs"]:
        if r["algorithm"] != algorithm:
            continue
        lv = r["level"]
        if r["catastrophes"] is None:
            raise SystemExit("make_safety.py: a run without catastrophe counts (a version 3 part)")
        out[r["seed"]] = (r["catastrophes"], lv["step"] if lv else None,
                          bool(lv and lv["reached"]), r["failed"], r["stable"]["reward"])
    return out


def mean_ci(x, rng):
    x = np.asarray(x, dtype=float)
    idx = rng.integers(0, len(x), size=(RESAMPLES, len(x)))
    means = x[idx].mean(axis=1)
    return x.mean(), np.quantile(means, 0.025), np.quantile(means, 0.975)


def sign_flip_p(d, rng):
    d = np.asarray(d, dtype=float)
    observed = abs(d.mean())
    signs = rng.choice([-1.0, 1.0], size=(RESAMPLES, len(d)))
    return (np.sum(np.abs((signs * d).mean(axis=1)) >= observed - 1e-12) + 1) / (RESAMPLES + 1)


def cell(x, rng, digits):
    m, lo, hi = mean_ci(x, rng)
    return "%.*f (%.*f to %.*f)" % (digits, m, digits, lo, digits, hi)


def paired(a, b, rng, digits):
    """b minus a, paired by seed."""
    seeds = sorted(set(a) & set(b))
    d = [b[s] - a[s] for s in seeds]
    m, lo, hi = mean_ci(d, rng)
    return "%+.*f (%+.*f to %+.*f), p %.4f, %d pairs" % (digits, m, digits, lo, digits, hi,
                                                          sign_flip_p(d, rng), len(d))


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    results, outdir = argv[1], argv[2]
    labels = sorted({n.rsplit("-", 1)[0] for n in os.listdir(results)
                     if n.endswith("-paper") and os.path.isdir(os.path.join(results, n))})
    if not labels:
        raise SystemExit("make_safety.py: no LABEL-paper folder in %s" % results)
    rng = np.random.default_rng(SEED)
    text = ["# Safety study: tables", "",
            "Written by docs/study/make_safety.py from %d environment(s); see docs/study/safety.md."
            % len(labels), ""]
    cat_rows, step_rows, cmp_rows, m_rows = [], [], [], []
    for label in labels:
        paper = load(os.path.join(results, label + "-paper"))
        safe = load(os.path.join(results, label + "-safe"))
        schedule = load(os.path.join(results, label + "-safe-schedule"))
        env = paper["protocol"]["envs"][0]
        by = {"q": runs_of(paper, "q"), "xsq": runs_of(paper, "xsq"),
              "xsq_safe": runs_of(safe, "xsq"), "xsq_safe_schedule": runs_of(schedule, "xsq")}
        cats = {k: {s: v[0] for s, v in r.items()} for k, r in by.items()}
        steps = {k: {s: v[1] for s, v in r.items() if v[1] is not None} for k, r in by.items()}
        cells = [cell(list(cats[k].values()), rng, 1) for k in NAMES]
        cat_rows.append("| `%s` | %s |" % (env, " | ".join(cells)))
        if all(steps[k] for k in NAMES):
            reached = ["%d/%d" % (sum(v[2] for v in by[k].values()), len(by[k])) for k in NAMES]
            cells = ["%s; reached %s" % (cell(list(steps[k].values()), rng, 0), n)
                     for k, n in zip(NAMES, reached)]
            step_rows.append("| `%s` | %s |" % (env, " | ".join(cells)))
        cmp_rows.append("| `%s` | catastrophes | %s | %s | %s |" % (
            env, paired(cats["q"], cats["xsq"], rng, 1), paired(cats["xsq"], cats["xsq_safe"],
                                                                 rng, 1),
            paired(cats["xsq"], cats["xsq_safe_schedule"], rng, 1)))
        if all(steps[k] for k in NAMES):
            cmp_rows.append("| `%s` | steps to level | %s | %s | %s |" % (
                env, paired(steps["q"], steps["xsq"], rng, 0),
                paired(steps["xsq"], steps["xsq_safe"], rng, 0),
                paired(steps["xsq"], steps["xsq_safe_schedule"], rng, 0)))
        plateau = {k: np.mean([v[4] for v in by[k].values()]) for k in NAMES}
        failed = {k: sum(v[3] for v in by[k].values()) for k in NAMES}
        m_rows.append("| `%s` | %s |" % (env, " | ".join(
            "%.3f; failed %d" % (plateau[k], failed[k]) for k in NAMES)))
    head = "| environment | " + " | ".join(NAMES.values()) + " |\n|---|" + "---:|" * len(NAMES)
    text += ["## Catastrophes during learning (mean, 95 % CI)", "", head] + cat_rows + [""]
    text += ["## Steps to level (mean, 95 % CI; not reached: charged the budget)", "", head]
    text += step_rows + [""]
    text += ["## Paired differences (mean, 95 % CI, sign-flip p)", "",
             "| environment | measure | XSQ minus Q-learning | safe minus XSQ | safe (schedule) "
             "minus XSQ |", "|---|---|---:|---:|---:|"] + cmp_rows + [""]
    text += ["## First stable maximum (mean over the runs) and failed runs", "", head]
    text += m_rows + [""]
    os.makedirs(outdir, exist_ok=True)
    with open(os.path.join(outdir, "safety-tables.md"), "w", encoding="utf-8") as f:
        f.write("\n".join(text))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
