#!/usr/bin/python3
"""Plots a `tegel sweep` result: error (mean LDR-FLIP) against time, both on log scales.

Usage: plot_sweep.py DIR/results.json OUT.png

One series per axis (one colour and marker each, points joined in the order the values
were swept), every point labelled with its value, the Pareto front (no other point both
faster and more accurate) drawn as a dashed black staircase with ringed points. Time is
prepare + render (medians); a thin bar reaches left to the fastest run. A point with zero error (equal to the ground truth) cannot
sit on a log axis; it is drawn at the bottom edge and labelled "= truth".
Needs matplotlib (Debian python3-matplotlib; scripts/setup.sh installs it).
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib import ticker  # noqa: E402


def place_labels(fig, ax, labels):
    """Labels each point beside it, trying a few offsets so that labels do not overlap;
    a label with no free spot is left out (its point stays, its value is in results.md)."""
    fig.canvas.draw()
    to_px = ax.transData.transform
    placed = []  # boxes in display pixels
    offsets = [(4, 3), (4, -11), (-4, 3), (-4, -11), (4, 12), (4, -20), (-4, 12), (-4, -20)]
    for x, y, text, colour in sorted(labels, key=lambda l: (len(l[2]), l[0])):
        px, py = to_px((x, y))
        k = fig.dpi / 72.0  # points -> pixels
        w, h = k * (4.3 * len(text) + 1), k * 8.0  # 7 pt text
        for dx, dy in offsets:
            x0 = px + k * dx if dx > 0 else px + k * dx - w
            box = (x0, py + k * dy, x0 + w, py + k * dy + h)
            if all(box[2] < b[0] or box[0] > b[2] or box[3] < b[1] or box[1] > b[3] for b in placed):
                placed.append(box)
                ax.annotate(text, (x, y), textcoords="offset points", xytext=(dx, dy), fontsize=7,
                            color=colour, ha="left" if dx > 0 else "right")
                break


def main(argv):
    if len(argv) != 3:
        sys.stderr.write("usage: plot_sweep.py results.json out.png\n")
        return 2
    with open(argv[1]) as f:
        res = json.load(f)
    pts = [p for p in res["points"] if "skipped" not in p]
    if not pts:
        sys.stderr.write("plot_sweep.py: no measured points\n")
        return 1

    positive = [p["flip_mean"] for p in pts if p["flip_mean"] > 0]
    floor = (min(positive) / 3.0) if positive else 1e-4

    def y_of(p):
        return p["flip_mean"] if p["flip_mean"] > 0 else floor

    series = []
    for p in pts:
        if p["series"] not in series:
            series.append(p["series"])

    # axes whose error does not change (tile, usually sah_bins and math): pure time knobs,
    # shown again as bars on the right, where they do not pile up on one spot
    time_only = []
    for s in series:
        ys = [p["flip_mean"] for p in pts if p["series"] == s]
        if s != "base" and len(ys) > 1 and max(ys) - min(ys) <= 0.01 * max(max(ys), 1e-9):
            time_only.append(s)
    if time_only:
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 6.5), dpi=110,
                                     gridspec_kw={"width_ratios": [3.2, 1]})
    else:
        fig, ax = plt.subplots(figsize=(10, 6.5), dpi=110)
        bx = None
    markers = "osD^vP*Xh<>p"
    cmap = plt.get_cmap("tab10")
    labels = []  # (x, y, text, colour), placed after the axes limits are known
    for i, s in enumerate(series):
        sp = [p for p in pts if p["series"] == s]
        xs = [1e3 * p["render_s"] for p in sp]
        ys = [y_of(p) for p in sp]
        style = dict(color=cmap(i % 10), marker=markers[i % len(markers)])
        if s == "base":
            ax.scatter(xs, ys, s=90, label="base settings (scene + sweep flags)", zorder=4, edgecolors="black", **style)
        else:
            ax.plot(xs, ys, linewidth=1.2, markersize=6, label=s, alpha=0.9, zorder=3, **style)
        # thin bar from the fastest run to the median: how much the machine's load moved it
        lo = [1e3 * p.get("render_min_s", p["render_s"]) for p in sp]
        ax.hlines(ys, lo, xs, colors=[cmap(i % 10)], linewidth=0.8, alpha=0.5, zorder=2)
        for p, x, y in zip(sp, xs, ys):
            text = p["label"].split("=", 1)[-1] if s != "base" else "base"
            if p["flip_mean"] <= 0:
                text += " (= truth)"
            labels.append((x, y, text, cmap(i % 10)))

    # the base settings where an axis point has them (no "base" series of its own)
    based = [p for p in pts if p.get("base") and p["series"] != "base"]
    if based and "base" not in series:
        ax.scatter([1e3 * p["render_s"] for p in based], [y_of(p) for p in based], s=150, marker="s",
                   facecolors="none", edgecolors="0.3", linewidths=1.2, zorder=4,
                   label="base settings (scene + sweep flags)")

    # Pareto front: a staircase through the non-dominated points, sorted by time
    front = sorted((1e3 * p["render_s"], y_of(p)) for p in pts if p.get("pareto"))
    if front:
        fx, fy = [front[0][0]], [front[0][1]]
        for x, y in front[1:]:
            fx += [x, x]
            fy += [fy[-1], y]
        ax.plot(fx, fy, "k--", linewidth=1.0, label="Pareto front", zorder=2)
        ax.scatter([x for x, _ in front], [y for _, y in front], s=140, facecolors="none",
                   edgecolors="black", linewidths=1.2, zorder=5)

    ax.set_xscale("log")
    ax.set_yscale("log")
    # ticks at 1, 2, 5 x 10^k with plain numbers, readable even over a narrow range
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(ticker.FuncFormatter(lambda v, _: "%g" % v))
        axis.set_minor_formatter(ticker.NullFormatter())
    place_labels(fig, ax, labels)
    ax.set_xlabel("render time per frame (ms, median of %d, as the table's render column; thin bars reach to "
                  "the fastest run)" % res.get("reps", 1))
    ax.set_ylabel("mean LDR-FLIP against the ground truth (lower is better)")
    scene = res["scene"].split("/")[-1]
    ax.set_title("%s, %dx%d, %d threads: what accuracy costs in time" %
                 (scene, res["width"], res["height"], res["threads"]))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    if bx is not None:
        names, times, fastest, colours = [], [], [], []
        for s in time_only:
            i = series.index(s)
            for p in pts:
                if p["series"] == s:
                    names.append(p["label"])
                    times.append(1e3 * p["render_s"])
                    fastest.append(1e3 * p.get("render_min_s", p["render_s"]))
                    colours.append(cmap(i % 10))
        ypos = list(range(len(names)))[::-1]
        bx.barh(ypos, times, color=colours, alpha=0.85, label="median")
        bx.plot(fastest, ypos, "k|", markersize=12, label="fastest run")
        bx.legend(fontsize=7, loc="lower right")
        bx.set_yticks(ypos)
        bx.set_yticklabels(names, fontsize=7)
        bx.set_xlabel("render time per frame (ms)")
        bx.set_title("knobs that change only the time", fontsize=9)
        bx.grid(True, axis="x", alpha=0.3)
    fig.text(0.01, 0.005, "truth: " + res["truth"]["settings"], fontsize=6, color="0.4")
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    fig.savefig(argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
