#!/usr/bin/env python3
"""Tables and figure of the structure study (docs/study/structure.md).

    python3 docs/study/make_structure.py RESULTS OUTDIR

RESULTS holds one folder per environment (docs/study/run_structure.sh): the runner's outputs of q
and xsq, and characterise.md (xsq-experiment --characterise). Writes OUTDIR/structure-tables.md
and, when matplotlib is there, OUTDIR/structure.png. Needs numpy; every resampling uses a fixed
seed, so the same results give the same bytes.

Per environment: the similarity structure (value gap, action agreement, mean neighbours;
docs/similarity.md) and XSQ's gain over Q-learning, paired by seed: the mean over seeds of
(steps to level of q - steps of xsq) over the mean steps of q (a run that does not reach the level
is charged the budget), with its 95 % bootstrap interval. Across environments: Spearman's rank
correlation of each score with the gain, with a 95 % bootstrap interval over the environments
(10,000 resamples).
"""

import json
import os
import sys

import numpy as np

RESAMPLES = 10000
SEED = 20240229


def characterise(path):
    with open(path, encoding="utf-8") as f:
        rows = [l for l in f.read().splitlines() if l.startswith("| default")]
    if len(rows) != 1:
        raise SystemExit("make_structure.py: %s: expected one row of --characterise" % path)
    c = [x.strip() for x in rows[0].split("|")[1:-1]]
    num = lambda t: None if t == "n/a" else float(t)  # noqa: E731
    return {"env": c[1].strip("`"), "mean_neighbours": float(c[6]), "value_gap": num(c[8]),
            "action_agreement": num(c[9])}


def level_steps(summary, algorithm):
    return {r["seed"]: r["level"]["step"] for r in summary["runs"]
            if r["algorithm"] == algorithm and r["level"] is not None}


def ranks(x):
    order = np.argsort(x, kind="mergesort")
    r = np.empty(len(x))
    r[order] = np.arange(len(x), dtype=float)
    # average ranks of ties
    for v in np.unique(x):
        tie = x == v
        r[tie] = r[tie].mean()
    return r


def spearman(x, y):
    rx, ry = ranks(np.asarray(x, float)), ranks(np.asarray(y, float))
    if rx.std() == 0 or ry.std() == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    results, outdir = argv[1], argv[2]
    rng = np.random.default_rng(SEED)
    rows = []
    for label in sorted(os.listdir(results)):
        folder = os.path.join(results, label)
        if not os.path.isfile(os.path.join(folder, "characterise.md")):
            continue
        ch = characterise(os.path.join(folder, "characterise.md"))
        with open(os.path.join(folder, "summary.json"), encoding="utf-8") as f:
            s = json.load(f)
        q, x = level_steps(s, "q"), level_steps(s, "xsq")
        seeds = sorted(set(q) & set(x))
        if not seeds:
            continue
        dq = np.array([q[k] for k in seeds], float)
        d = np.array([q[k] - x[k] for k in seeds], float)
        base = dq.mean()
        gain = d.mean() / base if base > 0 else 0.0
        idx = rng.integers(0, len(d), size=(RESAMPLES, len(d)))
        boot = d[idx].mean(axis=1) / np.maximum(dq[idx].mean(axis=1), 1e-12)
        rows.append(dict(ch, label=label, gain=gain, lo=float(np.quantile(boot, 0.025)),
                         hi=float(np.quantile(boot, 0.975)), pairs=len(seeds)))
    if len(rows) < 3:
        raise SystemExit("make_structure.py: fewer than 3 environments in %s" % results)
    text = ["# Structure study: tables", "",
            "Written by docs/study/make_structure.py; see docs/study/structure.md.", "",
            "| environment | mean neighbours | value gap | action agreement | XSQ's gain in steps "
            "to level (95 % CI) | pairs |", "|---|---:|---:|---:|---:|---:|"]
    fmt = lambda v: "n/a" if v is None else "%.4f" % v  # noqa: E731
    for r in rows:
        text.append("| `%s` | %.2f | %s | %s | %+.3f (%+.3f to %+.3f) | %d |" % (
            r["label"], r["mean_neighbours"], fmt(r["value_gap"]), fmt(r["action_agreement"]),
            r["gain"], r["lo"], r["hi"], r["pairs"]))
    text += ["", "| score | Spearman's rho with the gain | 95 % CI (bootstrap over environments) "
             "| environments |", "|---|---:|---:|---:|"]
    for score in ("value_gap", "action_agreement", "mean_neighbours"):
        use = [r for r in rows if r[score] is not None]
        sx = np.array([r[score] for r in use], float)
        gy = np.array([r["gain"] for r in use], float)
        rho = spearman(sx, gy)
        boots = []
        for _ in range(RESAMPLES):
            i = rng.integers(0, len(use), size=len(use))
            boots.append(spearman(sx[i], gy[i]))
        boots = np.array([b for b in boots if not np.isnan(b)])
        lo, hi = (np.quantile(boots, 0.025), np.quantile(boots, 0.975)) if len(boots) else (
            float("nan"), float("nan"))
        text.append("| %s | %+.3f | %+.3f to %+.3f | %d |" % (score, rho, lo, hi, len(use)))
    os.makedirs(outdir, exist_ok=True)
    with open(os.path.join(outdir, "structure-tables.md"), "w", encoding="utf-8") as f:
        f.write("\n".join(text) + "\n")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("make_structure.py: matplotlib missing: no figure", file=sys.stderr)
        return 0
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, score in zip(axes, ("value_gap", "action_agreement")):
        use = [r for r in rows if r[score] is not None]
        ax.errorbar([r[score] for r in use], [r["gain"] for r in use],
                    yerr=[[r["gain"] - r["lo"] for r in use], [r["hi"] - r["gain"] for r in use]],
                    fmt="o")
        for r in use:
            ax.annotate(r["label"], (r[score], r["gain"]), fontsize=7)
        ax.set_xlabel(score.replace("_", " "))
        ax.set_ylabel("XSQ's relative gain in steps to level")
        ax.axhline(0.0, color="grey", lw=0.5)
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, "structure.png"), dpi=100, metadata={"Software": None})
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
