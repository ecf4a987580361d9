#!/usr/bin/env python3
"""Draws the figures of an xsq-experiment run from its summary.json.

    python3 plot.py DIR/summary.json OUT_DIR

writes OUT_DIR/curves.png and OUT_DIR/curves.svg (the analogue of the paper's Figure 2: one panel
per scenario, and one row per configuration, mean test return against learning steps with a band
of one standard deviation, one colour per algorithm) and OUT_DIR/maps.png (the analogue of its
Figure 1: the scenarios' cells coloured by type, start and goal marked).

Needs matplotlib (Debian: python3-matplotlib). Exit status: 0 drawn, 2 bad arguments or input,
3 matplotlib is missing. The same summary gives the same bytes (no dates, fixed SVG ids).
"""

import json
import os
import sys

# Colours by algorithm (matplotlib's tab10), so a figure's colours do not depend on what else ran.
COLOURS = {
    "q": "#1f77b4",
    "qlsmooth_act": "#ff7f0e",
    "qlsmooth_obs": "#2ca02c",
    "qs": "#d62728",
    "xsq": "#9467bd",
}
START_COLOUR = "#d62728"
OTHER_COLOURS = ["#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"]

# Cell types of docs/gridworld.md: colour and legend text.
CELLS = {
    ".": ("#ffffff", "open"),
    "S": ("#ffffff", "open"),
    "#": ("#4d4d4d", "obstacle"),
    "~": ("#7fb2e5", "cliff"),
    "G": ("#8fd18f", "goal"),
}


def colour_of(algorithm, order):
    if algorithm in COLOURS:
        return COLOURS[algorithm]
    others = [a for a in order if a not in COLOURS]
    return OTHER_COLOURS[others.index(algorithm) % len(OTHER_COLOURS)]


def fine_grid(base, k):
    """The base map at cell size k, as rows of characters (docs/gridworld.md, scaling)."""
    rows = []
    for line in base:
        fine = "".join(ch * k for ch in line)
        rows.extend([fine] * k)
    return rows


def plot_curves(plt, summary, out_dir):
    protocol = summary["protocol"]
    configs = [c["label"] for c in summary["configurations"]]
    scenarios = protocol["scenarios"]
    algorithms = protocol["algorithms"]
    groups = {(g["config"], g["scenario"], g["algorithm"]): g for g in summary["groups"]}
    worlds = {(w["config"], w["scenario"]): w for w in summary["worlds"]}
    nrows, ncols = len(configs), len(scenarios)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.6 * nrows + 0.6),
                             squeeze=False, sharey=True)
    handles = {}
    for r, config in enumerate(configs):
        for c, scenario in enumerate(scenarios):
            ax = axes[r][c]
            for algorithm in algorithms:
                g = groups[(config, scenario, algorithm)]
                steps = g["curve"]["steps"]
                mean = g["curve"]["mean"]
                sd = g["curve"]["sd"]
                colour = colour_of(algorithm, algorithms)
                line, = ax.plot(steps, mean, color=colour, linewidth=1.4, label=g["name"])
                ax.fill_between(steps, [m - s for m, s in zip(mean, sd)],
                                [m + s for m, s in zip(mean, sd)], color=colour, alpha=0.18,
                                linewidth=0)
                handles[g["name"]] = line
            optimum = worlds[(config, scenario)]["optimal_return"]
            if optimum is not None:
                line = ax.axhline(optimum, color="black", linestyle="--", linewidth=0.8,
                                  label="optimum")
                handles["optimum"] = line
            title = "Scenario %d" % scenario
            if len(configs) > 1:
                title += "\n" + config
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("learning steps")
            if c == 0:
                ax.set_ylabel("mean test return")
            ax.set_ylim(-210, 110)
            ax.grid(True, linewidth=0.3, alpha=0.5)
    fig.legend(list(handles.values()), list(handles.keys()), loc="lower center",
               ncol=min(len(handles), 6), frameon=False)
    fig.suptitle("Mean test return ± 1 sd over %d runs" % len(protocol["seeds"]), fontsize=11)
    fig.tight_layout(rect=(0, 0.08 if nrows == 1 else 0.04, 1, 1))
    fig.savefig(os.path.join(out_dir, "curves.png"), dpi=110, metadata={"Software": None})
    fig.savefig(os.path.join(out_dir, "curves.svg"), metadata={"Date": None, "Creator": None})
    plt.close(fig)


def plot_maps(plt, summary, out_dir):
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch, Rectangle

    base = summary["base_map"]
    scenarios = summary["protocol"]["scenarios"]
    kinds = [".", "#", "~", "G"]
    cmap = ListedColormap([CELLS[k][0] for k in kinds])
    fig, axes = plt.subplots(1, len(scenarios), figsize=(3.8 * len(scenarios), 4.4),
                             squeeze=False)
    start = [(r, line.index("S")) for r, line in enumerate(base) if "S" in line][0]
    states = {w["scenario"]: w["states"] for w in summary["worlds"]
              if w["config"] == summary["configurations"][0]["label"]}
    for i, k in enumerate(scenarios):
        ax = axes[0][i]
        grid = fine_grid(base, k)
        data = [[kinds.index("." if ch == "S" else ch) for ch in row] for row in grid]
        ax.imshow(data, cmap=cmap, vmin=0, vmax=len(kinds) - 1, interpolation="nearest")
        rows, cols = len(grid), len(grid[0])
        # Cell borders.
        ax.set_xticks([x - 0.5 for x in range(cols + 1)], minor=True)
        ax.set_yticks([y - 0.5 for y in range(rows + 1)], minor=True)
        ax.grid(which="minor", color="#b0b0b0", linewidth=0.4 if k < 3 else 0.25)
        ax.tick_params(which="both", bottom=False, left=False, labelbottom=False,
                       labelleft=False)
        # Start: the fine cell (k*r + (k-1)//2, k*c + (k-1)//2) of docs/gridworld.md.
        sr, sc = k * start[0] + (k - 1) // 2, k * start[1] + (k - 1) // 2
        ax.add_patch(Rectangle((sc - 0.5, sr - 0.5), 1, 1, facecolor=START_COLOUR,
                               edgecolor="none"))
        ax.text(sc, sr, "S", ha="center", va="center", fontsize=max(6, 12 - 2 * k),
                fontweight="bold", color="white")
        goals = [(r, c) for r, row in enumerate(grid) for c, ch in enumerate(row) if ch == "G"]
        gr = sum(r for r, _ in goals) / len(goals)
        gc = sum(c for _, c in goals) / len(goals)
        ax.text(gc, gr, "G", ha="center", va="center", fontsize=10, fontweight="bold",
                color="#1a6b1a")
        title = "Scenario %d: %d x %d cells" % (k, rows, cols)
        if k in states:
            title += ", %d states" % states[k]
        ax.set_title(title, fontsize=10)
    legend = [Patch(facecolor=CELLS[kd][0], edgecolor="#808080", label=CELLS[kd][1])
              for kd in kinds]
    legend.append(Patch(facecolor=START_COLOUR, edgecolor="#808080", label="start"))
    fig.legend(handles=legend, loc="lower center", ncol=len(legend), frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 0.97))
    fig.savefig(os.path.join(out_dir, "maps.png"), dpi=110, metadata={"Software": None})
    plt.close(fig)


def main(argv):
    if len(argv) != 3:
        print("usage: plot.py SUMMARY.json OUT_DIR", file=sys.stderr)
        return 2
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        print("plot.py: matplotlib is not available (%s); install python3-matplotlib" % e,
              file=sys.stderr)
        return 3
    try:
        with open(argv[1], encoding="utf-8") as f:
            summary = json.load(f)
    except (OSError, ValueError) as e:
        print("plot.py: cannot read %s: %s" % (argv[1], e), file=sys.stderr)
        return 2
    if summary.get("schema") != "xsq-experiment/summary/1":
        print("plot.py: %s is not an xsq-experiment summary (schema %r)"
              % (argv[1], summary.get("schema")), file=sys.stderr)
        return 2
    matplotlib.rcParams["svg.hashsalt"] = "xsq-experiment"
    matplotlib.rcParams["path.simplify"] = True
    plot_curves(plt, summary, argv[2])
    # maps.png draws grid-world scenarios; other environments (worlds without rows and cols in
    # summary.json) have no map to draw.
    if summary.get("base_map") and all("rows" in w for w in summary["worlds"]):
        plot_maps(plt, summary, argv[2])
    else:
        print("plot.py: not a grid world: no maps.png (curves only)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
