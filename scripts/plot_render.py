#!/usr/bin/env python3
"""Plots render_bench's CSV: relative mean absolute error against render time (log-log), one panel
per light and one curve per caustic method, so methods are compared at equal time."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STYLE = {"mis": ("C0", "D"), "mis-session13": ("C5", "d"), "mis-unbiased": ("C4", "v"),
         "connect": ("C1", "o"), "connect-session13": ("C2", "o"), "path-trace": ("C3", "s")}


def main(src, dst):
    rows = list(csv.DictReader(open(src)))
    lights = list(dict.fromkeys(r["light"] for r in rows))
    fig, axes = plt.subplots(1, len(lights), figsize=(5 * len(lights), 4.6), squeeze=False)
    for ax, light in zip(axes[0], lights):
        methods = list(dict.fromkeys(r["method"] for r in rows if r["light"] == light))
        for method in methods:
            pts = [r for r in rows if r["light"] == light and r["method"] == method]
            color, marker = STYLE.get(method, ("C7", "x"))
            ax.plot([float(r["seconds"]) for r in pts], [float(r["rel_mae"]) for r in pts],
                    marker=marker, color=color, label=method)
            for r in pts:
                ax.annotate(r["samples"], (float(r["seconds"]), float(r["rel_mae"])),
                            fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"{light} light")
        ax.set_xlabel("render time (s, 2 threads); labels: spp")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0][0].set_ylabel("mean absolute error / mean of the reference (floor pixels)")
    fig.suptitle("Glass-ball caustic: connections, path tracing and both by MIS")
    fig.tight_layout()
    fig.savefig(dst, dpi=100)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
