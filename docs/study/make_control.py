#!/usr/bin/env python3
"""Tables and figures of the classic-control study (docs/study/control.md).

    python3 docs/study/make_control.py RESULTS OUTDIR

RESULTS holds one xsq-experiment output folder per task and resolution, named TASK-BINS
(docs/study/run_control.sh writes them). Writes OUTDIR/control-tables.md, OUTDIR/control.png
(the mean greedy curves) and OUTDIR/control-gain.png (propagation's paired gain in area over
the task's common horizon against the number of states). Needs numpy and matplotlib; every resampling uses a fixed seed, so the same
results give the same bytes.

Per run, from its greedy curve in summary.json (the mean return of 21 test episodes at each
evaluation point):
- steps to level: the first evaluation step from which the curve stays at or above the task's
  reference ("solved") return to the end; a run that never does is "not reached" and charged the
  budget;
- final return: the mean of the curve's last 5 points (the last eighth of the budget), less noisy
  than the last point alone;
- area: the mean of the whole curve, the learning speed at this budget;
- failed: the run's first stable maximum is at most the task's failure return (the runner's
  metric, docs/protocol.md).
Cells are means with 95% bootstrap intervals over the 100 runs; a propagating variant is compared
with its base on the same seeds (paired differences, 95% bootstrap interval, two-sided sign-flip
permutation p).
"""

import json
import os
import sys

import numpy as np

BASES = [("q", "xsq", "Q-learning"), ("sarsa", "xsq_sarsa", "SARSA"),
         ("expected_sarsa", "xsq_expected_sarsa", "Expected SARSA")]
TASKS = ["mountaincar", "pendulum", "cartpole", "acrobot"]
LAST = 5
RESAMPLES = 10000


def load(folder):
    with open(os.path.join(folder, "summary.json")) as f:
        s = json.load(f)
    world = s["worlds"][0]
    steps = s["groups"][0]["curve"]["steps"]
    runs = {}
    for r in s["runs"]:
        runs.setdefault(r["algorithm"], {})[r["seed"]] = r
    return s, world, steps, runs


def per_run(run, steps, level):
    curve = np.asarray(run["curve"], dtype=float)
    above = curve >= level
    # the first index from which every point is at or above the level
    reach = None
    for i in range(len(curve) - 1, -1, -1):
        if not above[i]:
            break
        reach = i
    return {
        "to_level": steps[reach] if reach is not None else steps[-1],
        "reached": reach is not None,
        "final": float(curve[-LAST:].mean()),
        "area": float(curve.mean()),
        "failed": bool(run["failed"]),
    }


def boot_mean(x, rng):
    x = np.asarray(x, dtype=float)
    idx = rng.integers(0, len(x), size=(RESAMPLES, len(x)))
    means = x[idx].mean(axis=1)
    return float(x.mean()), float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def sign_flip_p(d, rng):
    d = np.asarray(d, dtype=float)
    observed = abs(d.mean())
    if observed == 0.0:
        return 1.0
    signs = rng.choice([-1.0, 1.0], size=(RESAMPLES, len(d)))
    null = np.abs((signs * d).mean(axis=1))
    return float((1 + np.sum(null >= observed - 1e-12 * observed)) / (RESAMPLES + 1))


def fmt_num(v, digits):
    text = f"{v:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text  # no "-0.00"


def fmt_ci(m, lo, hi, digits=1):
    return f"{fmt_num(m, digits)} [{fmt_num(lo, digits)}, {fmt_num(hi, digits)}]"


def fmt_steps(m, lo, hi):
    return fmt_ci(m / 1e6, lo / 1e6, hi / 1e6, 2)


def fmt_p(p):
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    results, outdir = sys.argv[1], sys.argv[2]
    cells = []  # (task, bins, world, steps, metrics by algorithm and seed)
    for task in TASKS:
        found = []
        for name in os.listdir(results):
            if name.startswith(task + "-") and os.path.isfile(
                    os.path.join(results, name, "summary.json")):
                found.append(int(name[len(task) + 1:]))
        for bins in sorted(found):
            s, world, steps, runs = load(os.path.join(results, f"{task}-{bins}"))
            level = world["reference_return"]
            metrics = {a: {seed: per_run(r, steps, level) for seed, r in by.items()}
                       for a, by in runs.items()}
            cells.append((task, bins, world, steps, metrics, s["protocol"]))
    if not cells:
        sys.exit(f"make_control.py: no TASK-BINS result folders in {results}")

    rng = np.random.default_rng(20261223)
    out = []
    w = out.append
    w("# Classic-control study: every cell\n")
    w("Written by `make_control.py` from the runner's outputs (docs/study/control.md has the "
      "commands). Mean [95% bootstrap interval] over the runs of each cell; steps in millions; "
      f"*final* is the mean greedy return of a run's last {LAST} evaluation points; *area* the "
      "mean of its whole curve; *reached* the runs whose curve stays at or above the reference "
      "return from some point to the end (the others are charged the budget in *steps to "
      "level*); *failed* the runs whose first stable maximum is at most the failure return.\n")
    # The headline: per cell, Q-learning and XSQ (Q-learning + propagation), and every base's
    # paired gain in final return.
    w("\n## Headline\n")
    w("Final greedy return (mean of the last 5 evaluation points, mean over 100 runs) of "
      "Q-learning and of XSQ (Q-learning + propagation), and each base's paired gain in final "
      "return from propagation (mean [95% bootstrap interval]); *reached*: runs that hold the "
      "reference return to the end, Q-learning / XSQ.\n")
    w("| task | bins (states) | budget | Q-learning | XSQ | gain: Q | gain: SARSA "
      "| gain: Expected SARSA | reached |")
    w("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for task, bins, world, steps, metrics, proto in cells:
        row = [task, f"{bins} ({world['states']:,})", f"{proto['steps'] / 1e6:g} M"]
        for alg in ("q", "xsq"):
            row.append(f"{np.mean([x['final'] for x in metrics[alg].values()]):.1f}")
        for base, prop, _ in BASES:
            seeds = sorted(set(metrics[base]) & set(metrics[prop]))
            d = [metrics[prop][s]["final"] - metrics[base][s]["final"] for s in seeds]
            row.append(fmt_ci(*boot_mean(d, rng)))
        row.append(f"{sum(x['reached'] for x in metrics['q'].values())} / "
                   f"{sum(x['reached'] for x in metrics['xsq'].values())}")
        w("| " + " | ".join(row) + " |")

    gains = []  # (task, base, states, metric, mean, lo, hi, p)
    for task, bins, world, steps, metrics, proto in cells:
        states = world["states"]
        w(f"\n## {task}, bins={bins} ({states:,} states)\n")
        w(f"Budget {proto['steps']:,} steps, evaluation every {proto['eval_every']:,} steps on "
          f"{proto['eval_episodes']} episodes, seeds {min(proto['seeds'])}-{max(proto['seeds'])}; "
          f"reference return {world['reference_return']:g}, failure return "
          f"{world['min_return']:g}.\n")
        w("| algorithm | final | area | steps to level | reached | failed |")
        w("|---|---:|---:|---:|---:|---:|")
        for base, prop, label in BASES:
            for alg, name in ((base, label), (prop, label + " + propagation")):
                if alg not in metrics:
                    continue
                m = list(metrics[alg].values())
                final = boot_mean([x["final"] for x in m], rng)
                area = boot_mean([x["area"] for x in m], rng)
                lvl = boot_mean([x["to_level"] for x in m], rng)
                reached = sum(x["reached"] for x in m)
                failed = sum(x["failed"] for x in m)
                w(f"| {name} | {fmt_ci(*final)} | {fmt_ci(*area)} | {fmt_steps(*lvl)} | "
                  f"{reached}/{len(m)} | {failed}/{len(m)} |")
        w("\nPropagation against its base, paired on the seeds (variant minus base):\n")
        w("| base | final | p | area | p | steps to level | p |")
        w("|---|---:|---:|---:|---:|---:|---:|")
        for base, prop, label in BASES:
            if base not in metrics or prop not in metrics:
                continue
            seeds = sorted(set(metrics[base]) & set(metrics[prop]))
            row = [label]
            for key, fmt in (("final", fmt_ci), ("area", fmt_ci), ("to_level", fmt_steps)):
                d = [metrics[prop][s][key] - metrics[base][s][key] for s in seeds]
                mean, lo, hi = boot_mean(d, rng)
                p = sign_flip_p(d, rng)
                row += [fmt(mean, lo, hi), fmt_p(p)]
                gains.append((task, label, states, key, mean, lo, hi, p))
            w("| " + " | ".join(row) + " |")

    # Does the gain grow with the number of states? Finest minus coarsest paired gain, over each
    # cell's own budget and over the task's common horizon (its smallest budget), since the
    # budgets grow with the resolution.
    w("\n## Does propagation's gain grow with the number of states?\n")
    w("The paired gain in area (variant minus base, mean [95% bootstrap interval]) at each "
      "resolution, and the finest minus the coarsest (the two gains come from different runs: "
      "the interval resamples each set of paired differences). The budgets grow with the "
      "resolution, so the second table takes every resolution's area over the task's common "
      "horizon, its coarsest budget (the evaluation points up to it).\n")
    hgains = []  # (task, base, states, mean, lo, hi) over the common horizon
    for horizon in (False, True):
        if horizon:
            w("\nOver the common horizon:\n")
        w("| task | base | coarse | medium | fine | fine - coarse |")
        w("|---|---|---:|---:|---:|---:|")
        for task in TASKS:
            tc = sorted((c for c in cells if c[0] == task), key=lambda c: c[2]["states"])
            if len(tc) < 2:
                continue
            common = min(c[5]["steps"] for c in tc)
            for base, prop, label in BASES:
                diffs, cols = [], []
                for c in tc:
                    m, steps = c[4], c[3]
                    if base not in m or prop not in m:
                        continue
                    seeds = sorted(set(m[base]) & set(m[prop]))
                    if horizon:
                        _, _, _, runs = load(os.path.join(results, f"{task}-{c[1]}"))
                        k = sum(1 for x in steps if x <= common)
                        d = [np.mean(runs[prop][s]["curve"][:k]) -
                             np.mean(runs[base][s]["curve"][:k]) for s in seeds]
                    else:
                        d = [m[prop][s]["area"] - m[base][s]["area"] for s in seeds]
                    d = np.asarray(d, dtype=float)
                    diffs.append(d)
                    ci = boot_mean(d, rng)
                    if horizon:
                        hgains.append((task, label, c[2]["states"]) + ci)
                    cols.append(f"{fmt_ci(*ci)} ({c[2]['states']:,})")
                if len(diffs) < 2:
                    continue
                a, b = diffs[-1], diffs[0]
                ia = rng.integers(0, len(a), size=(RESAMPLES, len(a)))
                ib = rng.integers(0, len(b), size=(RESAMPLES, len(b)))
                dd = a[ia].mean(axis=1) - b[ib].mean(axis=1)
                growth = (float(a.mean() - b.mean()), float(np.percentile(dd, 2.5)),
                          float(np.percentile(dd, 97.5)))
                cols += [""] * (3 - len(cols))
                w(f"| {task} | {label} | " + " | ".join(cols) + f" | {fmt_ci(*growth)} |")

    # The best propagating cell of each task against plain Q-learning at its resolution.
    w("\n## The best tabular XSQ result against resolution-matched Q-learning\n")
    w("Per task, the propagating cell (any base, any resolution) with the highest mean final "
      "return, against Q-learning at the same resolution (paired on the seeds), and the best "
      "Q-learning cell of the task.\n")
    w("| task | best propagating cell | its final | Q-learning there | paired difference | p "
      "| best Q-learning cell |")
    w("|---|---|---:|---:|---:|---:|---:|")
    for task in TASKS:
        tc = [c for c in cells if c[0] == task]
        if not tc:
            continue
        best = None
        for c in tc:
            for _, prop, label in BASES:
                if prop in c[4]:
                    mean = np.mean([x["final"] for x in c[4][prop].values()])
                    if best is None or mean > best[0]:
                        best = (mean, c, prop, label)
        mean, c, prop, label = best
        m = c[4]
        seeds = sorted(set(m["q"]) & set(m[prop]))
        d = [m[prop][s]["final"] - m["q"][s]["final"] for s in seeds]
        dm = boot_mean(d, rng)
        p = sign_flip_p(d, rng)
        qbest = max(tc, key=lambda cc: np.mean([x["final"] for x in cc[4]["q"].values()]))
        qmean = np.mean([x["final"] for x in qbest[4]["q"].values()])
        w(f"| {task} | {label} + propagation, bins={c[1]} | {mean:.1f} | "
          f"{np.mean([x['final'] for x in m['q'].values()]):.1f} | {fmt_ci(*dm)} | {fmt_p(p)} | "
          f"{qmean:.1f} (bins={qbest[1]}) |")

    with open(os.path.join(outdir, "control-tables.md"), "w") as f:
        f.write("\n".join(out) + "\n")

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("make_control.py: no matplotlib, figures not drawn", file=sys.stderr)
        return
    plt.rcParams["svg.hashsalt"] = "libxsq"
    colours = {"q": "C0", "xsq": "C0", "sarsa": "C1", "xsq_sarsa": "C1", "expected_sarsa": "C2",
               "xsq_expected_sarsa": "C2"}
    fig, axes = plt.subplots(len(TASKS), 3, figsize=(13, 3.0 * len(TASKS)), squeeze=False)
    for i, task in enumerate(TASKS):
        tc = [c for c in cells if c[0] == task]
        for j in range(3):
            ax = axes[i][j]
            if j >= len(tc):
                ax.axis("off")
                continue
            _, bins, world, steps, metrics, _ = tc[j]
            x = np.asarray(steps) / 1e6
            for base, prop, label in BASES:
                for alg, style, name in ((base, "--", label), (prop, "-", label + " + prop.")):
                    if alg in metrics:
                        curves = np.array([r["curve"] for r in load_runs(tc[j], alg)])
                        ax.plot(x, curves.mean(axis=0), style, color=colours[alg], lw=1.2,
                                label=name)
            ax.axhline(world["reference_return"], color="k", ls=":", lw=0.8)
            ax.set_title(f"{task}, bins={bins} ({world['states']:,} states)", fontsize=9)
            ax.tick_params(labelsize=8)
            if i == len(TASKS) - 1:
                ax.set_xlabel("learning steps (millions)", fontsize=8)
            if j == 0:
                ax.set_ylabel("greedy return", fontsize=8)
    axes[0][0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, "control.png"), dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(TASKS), figsize=(13, 3.2), squeeze=False)
    for i, task in enumerate(TASKS):
        ax = axes[0][i]
        for k, (_, _, label) in enumerate(BASES):
            rows = sorted((g for g in hgains if g[0] == task and g[1] == label),
                          key=lambda g: g[2])
            if not rows:
                continue
            xs = np.array([g[2] for g in rows], dtype=float) * (1.0 + 0.08 * (k - 1))
            ys = np.array([g[3] for g in rows])
            err = np.array([[g[3] - g[4] for g in rows], [g[5] - g[3] for g in rows]])
            ax.errorbar(xs, ys, yerr=err, marker="o", ms=4, capsize=3, lw=1, color=f"C{k}",
                        label=label)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xscale("log")
        ax.set_title(task, fontsize=9)
        ax.set_xlabel("states", fontsize=8)
        ax.tick_params(labelsize=8)
    axes[0][0].set_ylabel("gain in mean greedy return\nover the common horizon\n(paired, 95% interval)",
                         fontsize=8)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, "control-gain.png"), dpi=90)
    plt.close(fig)


def load_runs(cell, alg):
    # the runs' curves in seed order (summary.json, loaded again: cells keep only the metrics)
    task, bins = cell[0], cell[1]
    path = os.path.join(sys.argv[1], f"{task}-{bins}")
    _, _, _, runs = load(path)
    return [runs[alg][s] for s in sorted(runs[alg])]


if __name__ == "__main__":
    main()
