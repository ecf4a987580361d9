#!/usr/bin/python3
"""Tables and figure of the propagation study (docs/study/README.md) from xsq-experiment outputs.

usage: make_study.py OUT_DIR --seeds NAME LABEL=RESULT_DIR... [--seeds NAME LABEL=RESULT_DIR...]

Each `--seeds NAME` starts a seed set (NAME as printed, e.g. 100-199); each RESULT_DIR after it is
an `xsq-experiment ... --grid xsq.threshold=linear,visits` output (summary/3) holding the eight
algorithms q, sarsa, expected_sarsa, double_q and their xsq_* variants on those seeds. Without any
`--seeds`, every RESULT_DIR is one seed set named "all". Writes OUT_DIR/tables.md and
OUT_DIR/study.png; the same inputs give the same bytes.

Every propagating variant is compared with its own base (xsq with q, xsq_sarsa with sarsa, ...),
paired by seed: the variant under `xsq.threshold=linear` or `=visits` against the base's runs of
the `linear` configuration (a base does not read the threshold). xsq-experiment's own paired
tables compare every algorithm with one reference, so these pairs are computed here, by the
runner's rule (docs/protocol.md "Statistics"): the median of the paired differences (variant
minus base), the two-sided Wilcoxon signed-rank test (zero differences dropped, average ranks for
ties, exact up to 50 nonzero differences without ties, else the normal approximation with the tie
correction and a continuity correction of 1/2), Holm's correction, and the verdict: "faster" when
the Holm-adjusted p < 0.05 and the median difference (or, at 0, W+ - W-) is negative, "slower"
when positive, else "no detectable difference"; a faster variant whose first stable maximum
reward is significantly lower by the same rule is "faster but lower". Holm's family is one seed
set: every environment, base and threshold of it, one family per statistic (steps to level L,
steps to the first stable maximum, its reward). Differences are rounded to the summaries' six
decimals before ranking, so equal differences tie. No bootstrap intervals are drawn here.

Steps to level L are the runner's (runs[].level: a run that never stays at L is censored at the
budget). Steps to the first stable maximum use the budget reading: a failed run counts the run's
last evaluation step (xsq-experiment --failed-step budget), so that a base that never learns is
not credited with few steps.
"""
import json
import math
import os
import sys

BASES = [("q", "Q-learning"), ("sarsa", "SARSA"), ("expected_sarsa", "Expected SARSA"),
         ("double_q", "Double Q")]
VARIANTS = [("base", None), ("xsq, linear", "xsq.threshold=linear"),
            ("xsq, visits", "xsq.threshold=visits")]
BASE_CONFIG = "xsq.threshold=linear"
ALPHA = 0.05
EXACT_MAX = 50


# ------------------------------------------------------------------------------ statistics

def quantile(xs, p):
    """Type-7 quantile (numpy's default)."""
    s = sorted(xs)
    h = (len(s) - 1) * p
    lo = int(math.floor(h))
    if lo + 1 >= len(s):
        return float(s[-1])
    return s[lo] + (h - lo) * (s[lo + 1] - s[lo])


def median(xs):
    return quantile(xs, 0.5)


def mean(xs):
    return sum(xs) / len(xs)


def wilson(k, n, z=1.959963984540054):
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def wilcoxon(diffs):
    """(n nonzero, W+, W-, p, exact) of the two-sided signed-rank test, the runner's rule."""
    d = [x for x in diffs if x != 0.0]
    n = len(d)
    if n == 0:
        return 0, 0.0, 0.0, 1.0, False
    order = sorted(range(n), key=lambda i: abs(d[i]))
    rank = [0.0] * n
    tie_term, ties, i = 0.0, False, 0
    while i < n:
        j = i
        while j + 1 < n and abs(d[order[j + 1]]) == abs(d[order[i]]):
            j += 1
        avg = (i + 1 + j + 1) / 2.0
        for k in range(i, j + 1):
            rank[order[k]] = avg
        if j > i:
            ties = True
            t = j - i + 1
            tie_term += t ** 3 - t
        i = j + 1
    wp = sum(r for r, x in zip(rank, d) if x > 0)
    wm = sum(r for r, x in zip(rank, d) if x < 0)
    if not ties and n <= EXACT_MAX:
        top = n * (n + 1) // 2
        counts = [0] * (top + 1)
        counts[0] = 1
        for k in range(1, n + 1):
            for s in range(top, k - 1, -1):
                counts[s] += counts[s - k]
        w = int(round(wp))
        below = sum(counts[:w + 1])
        above = sum(counts[w:])
        return n, wp, wm, min(1.0, 2 * min(below, above) / 2 ** n), True
    mu = n * (n + 1) / 4.0
    var = n * (n + 1) * (2 * n + 1) / 24.0 - tie_term / 48.0
    if not var > 0:
        return n, wp, wm, 1.0, False
    z = max(0.0, abs(wp - mu) - 0.5) / math.sqrt(var)
    return n, wp, wm, min(1.0, math.erfc(z / math.sqrt(2.0))), False


def holm(ps):
    order = sorted(range(len(ps)), key=lambda i: ps[i])  # stable, as the runner's
    out, running = [0.0] * len(ps), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(ps) - rank) * ps[i]))
        out[i] = running
    return out


class Paired:
    """Variant minus base, paired by seed."""

    def __init__(self, x, y):
        d = [round(a - b, 6) + 0.0 for a, b in zip(x, y)]
        self.pairs = len(d)
        self.median = median(d) + 0.0
        self.n, self.wp, self.wm, self.p, self.exact = wilcoxon(d)
        self.p_holm = self.p

    def direction(self):
        if self.median != 0:
            return -1 if self.median < 0 else 1
        return (self.wp > self.wm) - (self.wp < self.wm)

    def significant(self):
        return self.p_holm < ALPHA and self.direction() != 0


def verdict(steps, reward):
    if not steps.significant():
        return "no detectable difference"
    if steps.direction() > 0:
        return "slower"
    return "faster but lower" if reward.significant() and reward.direction() < 0 else "faster"


SHORT = {"faster": "faster", "slower": "slower", "no detectable difference": "n.d.",
         "faster but lower": "faster, lower"}


def pfmt(p):
    return "%.2g" % p if p >= 1e-4 else "<1e-4"


# ------------------------------------------------------------------------------ inputs

def load(path):
    with open(os.path.join(path, "summary.json"), encoding="utf-8") as f:
        s = json.load(f)
    if not s["schema"].startswith("xsq-experiment/summary/") or \
            int(s["schema"].rsplit("/", 1)[1]) < 3:
        raise SystemExit("make_study.py: %s: needs summary/3 (steps to level L)" % path)
    cells = {}
    for r in s["runs"]:
        cells.setdefault((r["config"], r["env"], r["algorithm"]), {})[r["seed"]] = r
    worlds = {w["env"]: w for w in s["worlds"]}
    last_step = s["protocol"]["steps"] - s["protocol"]["steps"] % s["protocol"]["eval_every"]
    return cells, worlds, last_step, s["protocol"]


def key_of(cfg, env, alg):
    if cfg is None:
        return (BASE_CONFIG, env, alg)
    return (cfg, env, "xsq" if alg == "q" else "xsq_" + alg)


def stable_step(r, last_step):
    return last_step if r["failed"] else r["stable"]["step"]


# ------------------------------------------------------------------------------ main

def parse(argv):
    sets, current = [], None
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--seeds":
            if i + 1 >= len(argv):
                raise SystemExit("make_study.py: --seeds needs a name")
            current = (argv[i + 1], [])
            sets.append(current)
            i += 2
            continue
        if "=" not in a:
            raise SystemExit("make_study.py: not LABEL=RESULT_DIR: %s" % a)
        if current is None:
            current = ("all", [])
            sets.append(current)
        current[1].append(tuple(a.split("=", 1)))
        i += 1
    return sets


def verdict_rows(titles, set_names, panels, which):
    """The rows of a verdict table: per environment, base and threshold, the verdict of each seed
    set on statistic `which` of the comparison (0: steps to level L, 1: steps to the first stable
    maximum) with its median paired difference, and whether every set agrees."""
    rows = ["| environment | base | threshold | " + " | ".join(set_names) + " | holds |",
            "|---|---|---|" + "---|" * len(set_names) + "---|"]
    for title in titles:
        for _, name in BASES:
            for vlabel, cfg in VARIANTS[1:]:
                words = []
                for sn in set_names:
                    p = panels[title].get(sn)
                    if p is None:
                        words.append(None)
                        continue
                    cmp = p["cmp"][(name, vlabel)]
                    words.append((verdict(cmp[which], cmp[2]), cmp[which].median))
                present = [w for w in words if w is not None]
                agree = present and all(w[0] == present[0][0] for w in present)
                rows.append("| %s | %s | %s | %s | %s |" % (
                    title, name, vlabel.split(", ")[1], " | ".join(
                        "-" if w is None else "%s (%s)" % (SHORT[w[0]], format(round(w[1]), "+,"))
                        for w in words),
                    SHORT[present[0][0]] if agree else "mixed"))
    return rows


def main(argv):
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    out = argv[1]
    sets = parse(argv[2:])
    os.makedirs(out, exist_ok=True)
    # panels[title][set name] = {"data": {base name: [cell per variant]}, "cmp": {...}}
    panels, titles, info = {}, [], {}
    for set_name, dirs in sets:
        comparisons = []  # (title, base name, variant label, level Paired, stable Paired, reward)
        for label, path in dirs:
            cells, worlds, last_step, proto = load(path)
            for env in proto["envs"]:
                title = label if len(worlds) == 1 else "%s %s" % (
                    label, env.replace("grid:scenario=", "S"))
                if title not in panels:
                    panels[title] = {}
                    titles.append(title)
                w = worlds[env]
                info[title] = (w["optimal_return"], w["level"], last_step, proto["steps"])
                data, cmp = {}, {}
                for alg, name in BASES:
                    base = cells[key_of(None, env, alg)]
                    seeds = sorted(base)
                    row = []
                    for vlabel, cfg in VARIANTS:
                        runs = cells[key_of(cfg, env, alg)]
                        if sorted(runs) != seeds:
                            raise SystemExit("make_study.py: %s: %s has other seeds than its "
                                             "base" % (path, key_of(cfg, env, alg)))
                        rs = [runs[s] for s in seeds]
                        lv = [r["level"]["step"] for r in rs]
                        st = [stable_step(r, last_step) for r in rs]
                        row.append({
                            "reward": mean([r["stable"]["reward"] for r in rs]),
                            "failed": sum(r["failed"] for r in rs), "n": len(rs),
                            "reached": sum(r["level"]["reached"] for r in rs),
                            "level": (median(lv), quantile(lv, 0.25), quantile(lv, 0.75)),
                            "stable_median": median(st), "stable_mean": mean(st)})
                        if cfg is not None:
                            bs = [base[s] for s in seeds]
                            c = (Paired(lv, [r["level"]["step"] for r in bs]),
                                 Paired(st, [stable_step(r, last_step) for r in bs]),
                                 Paired([r["stable"]["reward"] for r in rs],
                                        [r["stable"]["reward"] for r in bs]))
                            cmp[(name, vlabel)] = c
                            comparisons.append(c)
                    data[name] = row
                panels[title][set_name] = {"data": data, "cmp": cmp,
                                           "seeds": len(proto["seeds"])}
        for k in range(3):
            adj = holm([c[k].p for c in comparisons])
            for c, p in zip(comparisons, adj):
                c[k].p_holm = p

    set_names = [s for s, _ in sets]
    lines = ["# Propagation over one-step TD methods: the measured tables", "",
             "Generated by `make_study.py` from the runs listed in README.md (this folder); seed "
             "sets %s. Steps to level L: the first evaluation step from which the greedy return "
             "stays at or above L to the end (docs/protocol.md \"Statistics\"), a run that never "
             "does censored at the budget. Verdicts pair each propagating variant with its own "
             "base by seed (Wilcoxon signed-rank, Holm over each seed set's %d comparisons per "
             "statistic; the rule is in make_study.py's docstring)." % (
                 ", ".join(set_names),
                 len(titles) * len(BASES) * (len(VARIANTS) - 1)), ""]
    # The overview: one verdict per seed set and whether they agree.
    lines += ["## Verdicts on every seed set", "",
              "Steps to level L, variant against its base: *faster*, *slower*, *n.d.* (no "
              "detectable difference), *faster, lower* (faster but settles significantly lower: "
              "the plateau check on the first stable maximum reward). In brackets: the median "
              "paired difference of steps to L. *holds* is the verdict when every seed set "
              "gives it, else *mixed*.", "",
              ] + verdict_rows(titles, set_names, panels, 0)
    lines.append("")
    lines += ["The same for steps to the first stable maximum (budget reading):", ""
              ] + verdict_rows(titles, set_names, panels, 1)
    lines.append("")
    for title in titles:
        opt, level, last_step, steps = info[title]
        for sn in set_names:
            p = panels[title].get(sn)
            if p is None:
                continue
            lines += ["## %s, seeds %s (optimum %g, level L %s, %s steps, %d seeds)" % (
                title, sn, opt, "none" if level is None else "%g" % level,
                format(steps, ","), p["seeds"]), "",
                "Each cell: mean first stable maximum reward M; median [q1, q3] steps to L "
                "(runs that reached L); median and mean steps to the first stable maximum "
                "(budget reading); failed runs with the Wilson 95 % interval of the rate.", "",
                "| base | " + " | ".join(v for v, _ in VARIANTS) + " |",
                "|---|" + "---|" * len(VARIANTS)]
            for _, name in BASES:
                cellt = []
                for c in p["data"][name]:
                    lo, hi = wilson(c["failed"], c["n"])
                    cellt.append("M %.2f; L %s [%s, %s] (%d/%d); S %s, mean %s; failed %d/%d "
                                 "[%.0f-%.0f %%]" % (
                                     c["reward"], format(round(c["level"][0]), ","),
                                     format(round(c["level"][1]), ","),
                                     format(round(c["level"][2]), ","), c["reached"], c["n"],
                                     format(round(c["stable_median"]), ","),
                                     format(round(c["stable_mean"]), ","), c["failed"], c["n"],
                                     100 * lo, 100 * hi))
                lines.append("| %s | %s |" % (name, " | ".join(cellt)))
            lines += ["", "Paired against the base (variant minus base): median difference, "
                      "Holm-adjusted p, verdict.", "",
                      "| base | threshold | steps to L | steps to M | reward M |",
                      "|---|---|---|---|---|"]
            for _, name in BASES:
                for vlabel, _ in VARIANTS[1:]:
                    lv, st, rw = p["cmp"][(name, vlabel)]
                    lines.append("| %s | %s | %s, p %s: %s | %s, p %s: %s | %+.2f, p %s%s |" % (
                        name, vlabel.split(", ")[1],
                        format(round(lv.median), "+,"), pfmt(lv.p_holm), verdict(lv, rw),
                        format(round(st.median), "+,"), pfmt(st.p_holm), verdict(st, rw),
                        rw.median, pfmt(rw.p_holm),
                        ": lower" if rw.significant() and rw.direction() < 0 else
                        ": higher" if rw.significant() else ""))
            lines.append("")
    with open(os.path.join(out, "tables.md"), "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("make_study.py: no matplotlib; tables.md written, no figure", file=sys.stderr)
        return 0
    matplotlib.rcParams["svg.hashsalt"] = "xsq"
    cols = 4
    rows = (len(titles) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    colours = ["#4c72b0", "#dd8452", "#55a868"]
    markers = ["o", "s", "^", "D", "v"]
    names = [n for _, n in BASES]
    for ax, title in zip(axes.flat, titles):
        opt, level, last_step, steps = info[title]
        for v in range(len(VARIANTS)):
            for k, sn in enumerate(set_names):
                p = panels[title].get(sn)
                if p is None:
                    continue
                xs, med, lo, hi, filled = [], [], [], [], []
                for i, n in enumerate(names):
                    c = p["data"][n][v]
                    xs.append(i + (v - 1) * 0.27 + (k - (len(set_names) - 1) / 2) * 0.07)
                    med.append(c["level"][0])
                    lo.append(c["level"][0] - c["level"][1])
                    hi.append(c["level"][2] - c["level"][0])
                    if v == 0:
                        filled.append(True)
                    else:
                        lv, _, rw = p["cmp"][(n, VARIANTS[v][0])]
                        filled.append(verdict(lv, rw) == "faster")
                ax.errorbar(xs, med, yerr=[lo, hi], fmt="none", ecolor=colours[v], elinewidth=0.8)
                for x, m, f in zip(xs, med, filled):
                    ax.plot([x], [m], markers[k % len(markers)], color=colours[v], markersize=4,
                            markerfacecolor=colours[v] if f else "white")
        ax.set_title(title, fontsize=10)
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels(names, fontsize=8)
        ax.set_ylim(0, last_step * 1.05)
        ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(
            lambda y, _: "%dk" % (y / 1000) if y else "0"))
        ax.grid(axis="y", alpha=0.3)
    for ax in list(axes.flat)[len(titles):]:
        ax.axis("off")
    axes.flat[0].set_ylabel("steps to level L")
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], color=colours[v], marker="o", linestyle="", label=VARIANTS[v][0])
               for v in range(len(VARIANTS))]
    handles += [Line2D([], [], color="black", marker=markers[k % len(markers)], linestyle="",
                       markerfacecolor="white", label="seeds %s" % sn)
                for k, sn in enumerate(set_names)]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False)
    fig.suptitle("Steps to level L, median and quartiles per seed set (a run that never stays at "
                 "L counted at the budget); a variant's marker is filled when it is faster than "
                 "its base (paired verdict), hollow otherwise", fontsize=9)
    fig.tight_layout(rect=(0, 0.05, 1, 0.95))
    fig.savefig(os.path.join(out, "study.png"), dpi=110, metadata={"Software": None})
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
