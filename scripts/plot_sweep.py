#!/usr/bin/python3
"""Plots a `tegel sweep` result: error (mean LDR-FLIP) against time, both on log scales.

Usage: plot_sweep.py DIR/results.json OUT.png

One series per axis (one colour and marker each, points joined in the order the values
were swept), every point labelled with its value, the Pareto front (no other point both
faster and more accurate) drawn as a dashed black staircase with ringed points. Time is
prepare + render (medians). A point with zero error (equal to the ground truth) cannot
sit on a log axis; it is drawn at the bottom edge and labelled "= truth".
Needs matplotlib (Debian python3-matplotlib; scripts/setup.sh installs it).
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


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

    fig, ax = plt.subplots(figsize=(10, 6.5), dpi=110)
    markers = "osD^vP*Xh<>p"
    cmap = plt.get_cmap("tab10")
    for i, s in enumerate(series):
        sp = [p for p in pts if p["series"] == s]
        xs = [1e3 * p["total_s"] for p in sp]
        ys = [y_of(p) for p in sp]
        style = dict(color=cmap(i % 10), marker=markers[i % len(markers)])
        if s == "scene":
            ax.scatter(xs, ys, s=90, label="scene settings", zorder=4, edgecolors="black", **style)
        else:
            ax.plot(xs, ys, linewidth=1.2, markersize=6, label=s, alpha=0.9, zorder=3, **style)
        for p, x, y in zip(sp, xs, ys):
            text = p["label"].split("=", 1)[-1] if s != "scene" else "scene"
            if p["flip_mean"] <= 0:
                text += " (= truth)"
            ax.annotate(text, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7,
                        color=cmap(i % 10))

    # Pareto front: a staircase through the non-dominated points, sorted by time
    front = sorted((1e3 * p["total_s"], y_of(p)) for p in pts if p.get("pareto"))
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
    ax.set_xlabel("time per frame, prepare + render (ms, median of %d)" % res.get("reps", 1))
    ax.set_ylabel("mean LDR-FLIP against the ground truth (lower is better)")
    scene = res["scene"].split("/")[-1]
    ax.set_title("%s, %dx%d, %d threads: what accuracy costs in time" %
                 (scene, res["width"], res["height"], res["threads"]))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.text(0.01, 0.005, "truth: " + res["truth"]["settings"], fontsize=6, color="0.4")
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    fig.savefig(argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
