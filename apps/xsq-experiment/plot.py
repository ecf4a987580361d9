#!/usr/bin/env python3
"""Draws the figures of an xsq-experiment run from its summary.json.

    python3 plot.py DIR/summary.json OUT_DIR

writes OUT_DIR/curves.png and OUT_DIR/curves.svg (the analogue of the paper's Figure 2: one panel
per environment, and one row per configuration, mean test return against learning steps with a band
of one standard deviation, one colour per algorithm) and OUT_DIR/maps.png (the analogue of its
Figure 1: the grid worlds' cells coloured by type, start and goal marked, drawn from the summary's
"base_map" at each world's scale; or each world's own "layout": cliffwalking, frozenlake, taxi, or
grid worlds on different maps).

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


# Cell characters of Environment::layout() (docs/environments-toytext.md): colour, legend text.
LAYOUT_CELLS = {
    ".": ("#ffffff", "open"),
    "F": ("#e3f2fb", "frozen"),
    "H": ("#1f4e79", "hole"),
    "C": ("#7fb2e5", "cliff"),
    "#": ("#4d4d4d", "obstacle"),
    "~": ("#7fb2e5", "cliff"),
    "G": ("#8fd18f", "goal"),
    "S": (START_COLOUR, "start"),
}
# Taxi's four locations (Gymnasium's colours of R, G, Y, B).
TAXI_LOCATIONS = {"R": "#d62728", "G": "#2ca02c", "Y": "#bcbd22", "B": "#1f77b4"}


def draw_cells(ax, layout):
    """A layout of cell characters: one coloured square per character, S, G and H lettered."""
    from matplotlib.colors import ListedColormap
    kinds = sorted({ch for row in layout for ch in row}, key=list(LAYOUT_CELLS).index)
    cmap = ListedColormap([LAYOUT_CELLS[k][0] for k in kinds])
    ax.imshow([[kinds.index(ch) for ch in row] for row in layout], cmap=cmap, vmin=0,
              vmax=max(len(kinds) - 1, 1), interpolation="nearest")
    rows, cols = len(layout), len(layout[0])
    ax.set_xticks([x - 0.5 for x in range(cols + 1)], minor=True)
    ax.set_yticks([y - 0.5 for y in range(rows + 1)], minor=True)
    ax.grid(which="minor", color="#b0b0b0", linewidth=0.5)
    for r, row in enumerate(layout):
        for c, ch in enumerate(row):
            if ch in "SGH":
                ax.text(c, r, ch, ha="center", va="center", fontsize=10, fontweight="bold",
                        color="#1a6b1a" if ch == "G" else "white")
    return kinds, "%d x %d cells" % (rows, cols)


def draw_wall_map(ax, layout):
    """Taxi's wall map ('+---+', '|R: |', ...): cells at odd columns, '|' a wall between two."""
    from matplotlib.patches import Rectangle
    rows = len(layout) - 2
    cols = (len(layout[0]) - 1) // 2
    ax.set_xlim(-0.5, cols - 0.5)
    ax.set_ylim(rows - 0.5, -0.5)
    ax.set_aspect("equal")
    for r in range(rows):
        line = layout[r + 1]
        for c in range(cols):
            ch = line[2 * c + 1]
            if ch in TAXI_LOCATIONS:
                ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, facecolor=TAXI_LOCATIONS[ch],
                                       alpha=0.35, edgecolor="none"))
                ax.text(c, r, ch, ha="center", va="center", fontsize=12, fontweight="bold",
                        color=TAXI_LOCATIONS[ch])
        for c in range(cols + 1):
            if line[2 * c] == "|":
                ax.plot([c - 0.5, c - 0.5], [r - 0.5, r + 0.5], color="black", linewidth=3)
    ax.plot([-0.5, cols - 0.5], [-0.5, -0.5], color="black", linewidth=3)
    ax.plot([-0.5, cols - 0.5], [rows - 0.5, rows - 0.5], color="black", linewidth=3)
    ax.set_xticks([x - 0.5 for x in range(cols + 1)], minor=True)
    ax.set_yticks([y - 0.5 for y in range(rows + 1)], minor=True)
    ax.grid(which="minor", color="#b0b0b0", linewidth=0.5)
    return [], "%d x %d cells, walls in black" % (rows, cols)


def plot_layouts(plt, summary, out_dir):
    """maps.png from each world's own "layout" (those without one are left out)."""
    from matplotlib.patches import Patch
    first = summary["configurations"][0]["label"]
    worlds = [w for w in summary["worlds"] if w["config"] == first and w.get("layout")]
    fig, axes = plt.subplots(1, len(worlds), figsize=(max(3.8, 0.42 * max(
        len(w["layout"][0]) for w in worlds) + 1.2) * len(worlds), 4.4), squeeze=False)
    kinds = []
    for i, w in enumerate(worlds):
        ax = axes[0][i]
        layout = w["layout"]
        wall_map = layout[0].startswith("+")
        drawn, size = (draw_wall_map if wall_map else draw_cells)(ax, layout)
        kinds += [k for k in drawn if k not in kinds]
        ax.tick_params(which="both", bottom=False, left=False, labelbottom=False,
                       labelleft=False)
        ax.set_title("%s: %s, %d states" % (w["env"], size, w["states"]), fontsize=10)
    if kinds:
        legend = [Patch(facecolor=LAYOUT_CELLS[k][0], edgecolor="#808080",
                        label=LAYOUT_CELLS[k][1]) for k in kinds]
        fig.legend(handles=legend, loc="lower center", ncol=len(legend), frameon=False)
    fig.tight_layout(rect=(0, 0.08 if kinds else 0, 1, 0.97))
    fig.savefig(os.path.join(out_dir, "maps.png"), dpi=110, metadata={"Software": None})
    plt.close(fig)


# Line styles by algorithm, so that curves that lie on each other can still be told apart: the
# dashed and dotted ones are drawn over the solid ones.
STYLES = {
    "q": ("-", 1.6, 1),
    "xsq": ("-", 1.4, 2),
    "qlsmooth_act": ((0, (5, 3)), 1.4, 3),
    "qs": ((0, (6, 2, 1, 2)), 1.3, 4),
    "qlsmooth_obs": ((0, (1.2, 1.8)), 1.8, 5),
}


def style_of(algorithm):
    return STYLES.get(algorithm, ((0, (3, 1, 1, 1)), 1.3, 6))


def thousands(x, _pos=None):
    """Tick label in thousands: 20000 -> '20k'."""
    if x == 0:
        return "0"
    if abs(x) >= 1000:
        k = x / 1000.0
        return ("%dk" % k) if k == int(k) else ("%.1fk" % k)
    return "%g" % x


def run_curves(summary):
    """(config, env, algorithm) -> the runs' curves, for the bands' clipping."""
    out = {}
    for r in summary.get("runs", []):
        out.setdefault((r["config"], r["env"], r["algorithm"]), []).append(r["curve"])
    return out


def line_of(world):
    """The dashed line of a world: (value, label), the optimum, or the reference return where
    there is no optimum (summary.json files older than reference_return have none); None."""
    if world["optimal_return"] is not None:
        return world["optimal_return"], "optimum"
    if world.get("reference_return") is not None:
        return world["reference_return"], "reference"
    return None


def plot_curves(plt, summary, out_dir):
    from matplotlib.ticker import FuncFormatter, MaxNLocator
    protocol = summary["protocol"]
    configs = [c["label"] for c in summary["configurations"]]
    envs = protocol["envs"]
    algorithms = protocol["algorithms"]
    groups = {(g["config"], g["env"], g["algorithm"]): g for g in summary["groups"]}
    worlds = {(w["config"], w["env"]): w for w in summary["worlds"]}
    curves_of = run_curves(summary)
    nrows, ncols = len(configs), len(envs)
    fig, axes = plt.subplots(nrows, ncols,
                             figsize=(max(4.6 * ncols, 7.4),
                                      3.6 * nrows + 0.6 + (0.3 if ncols < 3 else 0)),
                             squeeze=False, sharey=True)
    # From the return of a failed run to the optimum (the grid world: -200 to 95), or to the
    # reference return where there is no optimum (the classic-control tasks), or the curves'
    # range where the environment has neither; never cutting off a curve below the failure
    # threshold (cartpole's is above its shortest episodes).
    lows = [w["min_return"] for w in summary["worlds"] if w["min_return"] is not None]
    highs = [line_of(w)[0] for w in summary["worlds"] if line_of(w) is not None]
    means = [m for g in summary["groups"] for m in g["curve"]["mean"]]
    lo = min(lows + means) if lows else min(means)
    hi = max(highs) if highs else max(means)
    span = (hi - lo) or 1.0
    ylim = (lo - 0.034 * span, hi + 0.05 * span)
    handles = {}
    letters = "abcdefghijklmnopqrstuvwxyz"
    for r, config in enumerate(configs):
        for c, env in enumerate(envs):
            ax = axes[r][c]
            drawn = []
            for algorithm in algorithms:
                g = groups[(config, env, algorithm)]
                steps = g["curve"]["steps"]
                mean = g["curve"]["mean"]
                sd = g["curve"]["sd"]
                colour = colour_of(algorithm, algorithms)
                dash, width, z = style_of(algorithm)
                line, = ax.plot(steps, mean, color=colour, linewidth=width, linestyle=dash,
                                label=g["name"], zorder=3 + z)
                # Mean ± 1 sd, clipped to the range the runs themselves reached at each point
                # (a band never shows a return no run had, e.g. above the optimum).
                runs = curves_of.get((config, env, algorithm))
                lower = [m - s for m, s in zip(mean, sd)]
                upper = [m + s for m, s in zip(mean, sd)]
                if runs:
                    lower = [max(v, min(col)) for v, col in zip(lower, zip(*runs))]
                    upper = [min(v, max(col)) for v, col in zip(upper, zip(*runs))]
                ax.fill_between(steps, lower, upper, color=colour, alpha=0.14, linewidth=0,
                                zorder=1)
                handles[g["name"]] = line
                drawn.append((g["name"], mean))
            # Curves that coincide at every point are named, since one hides the other.
            same = []
            for i in range(len(drawn)):
                for j in range(i + 1, len(drawn)):
                    if drawn[i][1] == drawn[j][1]:
                        same.append("%s = %s" % (drawn[i][0], drawn[j][0]))
            if same:
                ax.text(0.99, 0.03, "identical curves:\n" + "\n".join(same),
                        transform=ax.transAxes, ha="right", va="bottom", fontsize=7,
                        color="#404040", zorder=20,
                        bbox=dict(facecolor="white", alpha=0.8, edgecolor="none", pad=1.5))
            level = line_of(worlds[(config, env)])
            if level is not None:
                line = ax.axhline(level[0], color="black", linestyle="--", linewidth=0.8,
                                  label=level[1], zorder=2)
                handles[level[1]] = line
            title = env
            if len(configs) > 1:
                title += "\n" + config
            ax.set_title(title, fontsize=10)
            if nrows * ncols > 1:
                ax.text(-0.02, 1.02, "(%s)" % letters[(r * ncols + c) % len(letters)],
                        transform=ax.transAxes, ha="right", va="bottom", fontsize=10,
                        fontweight="bold")
            ax.set_xlabel("learning steps")
            ax.xaxis.set_major_locator(MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]))
            ax.xaxis.set_major_formatter(FuncFormatter(thousands))
            if c == 0:
                ax.set_ylabel("mean test return")
            ax.set_ylim(*ylim)
            ax.grid(True, linewidth=0.3, alpha=0.5)
    fig.legend(list(handles.values()), list(handles.keys()), loc="lower center",
               ncol=min(len(handles), 6 if ncols >= 3 else 3), frameon=False, handlelength=3)
    fig.suptitle("Mean test return ± 1 sd (clipped to the runs' range) over %d runs"
                 % len(protocol["seeds"]), fontsize=11)
    fig.tight_layout(rect=(0, (0.08 if nrows == 1 else 0.04) * (2 if ncols < 3 else 1), 1, 1))
    fig.savefig(os.path.join(out_dir, "curves.png"), dpi=110, metadata={"Software": None})
    fig.savefig(os.path.join(out_dir, "curves.svg"), metadata={"Date": None, "Creator": None})
    plt.close(fig)


def plot_maps(plt, summary, out_dir):
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch, Rectangle

    base = summary["base_map"]
    first = summary["configurations"][0]["label"]
    worlds = [w for w in summary["worlds"] if w["config"] == first]
    kinds = [".", "#", "~", "G"]
    cmap = ListedColormap([CELLS[k][0] for k in kinds])
    fig, axes = plt.subplots(1, len(worlds), figsize=(3.8 * len(worlds), 4.4),
                             squeeze=False)
    start = [(r, line.index("S")) for r, line in enumerate(base) if "S" in line][0]
    for i, w in enumerate(worlds):
        # The world's scale: its rows over the base map's (docs/gridworld.md, scaling).
        k = w["rows"] // len(base)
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
        ax.set_title("%s: %d x %d cells, %d states" % (w["env"], rows, cols, w["states"]),
                     fontsize=10)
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
    if summary.get("schema") not in ("xsq-experiment/summary/2", "xsq-experiment/summary/3"):
        print("plot.py: %s is not an xsq-experiment summary (schema %r)"
              % (argv[1], summary.get("schema")), file=sys.stderr)
        return 2
    matplotlib.rcParams["svg.hashsalt"] = "xsq-experiment"
    matplotlib.rcParams["path.simplify"] = True
    plot_curves(plt, summary, argv[2])
    # maps.png: worlds drawn from a common base map at their scales, else from their own
    # "layout"; an environment without a 2-D layout (an MDP file) has no picture.
    if summary.get("base_map") and all("rows" in w for w in summary["worlds"]):
        plot_maps(plt, summary, argv[2])
    elif any(w.get("layout") for w in summary["worlds"]):
        plot_layouts(plt, summary, argv[2])
    else:
        print("plot.py: no 2-D layout: no maps.png (curves only)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
