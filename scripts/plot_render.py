#!/usr/bin/env python3
"""Plots render_bench's CSV: relative RMSE (the reference's own noise taken out) against render
time, log-log, one panel per scene and one curve per method, so that the methods are compared at
equal time. Third argument (optional): the y axis' label (default: over the floor)."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STYLE = {"default": ("C0", "D"), "mis": ("C4", "v"), "connect": ("C1", "o"),
         "path-trace": ("C3", "s"), "light-trace": ("C2", "^"),
         "speclink default": ("C0", "D"), "cycles path tracing": ("C3", "s"),
         "cycles mnee": ("C1", "o")}


def main(src, dst, ylabel="relative RMSE over the floor"):
    rows = [r for r in csv.DictReader(open(src)) if float(r["rel_rmse"]) > 0.0]
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(1, len(scenes), figsize=(4.6 * len(scenes), 4.4), squeeze=False)
    for ax, scene in zip(axes[0], scenes):
        for method in dict.fromkeys(r["method"] for r in rows if r["scene"] == scene):
            pts = [r for r in rows if r["scene"] == scene and r["method"] == method]
            color, marker = STYLE.get(method, ("C7", "x"))
            ax.plot([float(r["seconds"]) for r in pts], [float(r["rel_rmse"]) for r in pts],
                    marker=marker, color=color, label=method)
            for r in pts:
                ax.annotate(r["samples"], (float(r["seconds"]), float(r["rel_rmse"])),
                            fontsize=6, xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(scene)
        ax.set_xlabel("render time (s, 2 threads); labels: spp")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel(ylabel)
    fig.tight_layout()
    fig.savefig(dst, dpi=100)


if __name__ == "__main__":
    main(*sys.argv[1:4])
