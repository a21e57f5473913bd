#!/usr/bin/env python3
"""Plots render_bench's CSV: relative mean absolute error against render time, one curve per light and
caustic method (log-log), so methods are compared at equal time."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src, dst):
    rows = list(csv.DictReader(open(src)))
    fig, ax = plt.subplots(figsize=(7, 5))
    curves = sorted({(r["light"], r["method"]) for r in rows})
    for i, (light, method) in enumerate(curves):
        pts = [r for r in rows if r["light"] == light and r["method"] == method]
        ax.plot([float(r["seconds"]) for r in pts], [float(r["rel_mae"]) for r in pts],
                marker={"mis": "D", "path-trace": "s"}.get(method, "o"),
                ls="-" if light.startswith("sphere") else "--", color=f"C{i}",
                label=f"{method}, {light} light")
        for r in pts:
            ax.annotate(r["samples"], (float(r["seconds"]), float(r["rel_mae"])),
                        fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("render time (s, 2 threads); labels: samples per pixel")
    ax.set_ylabel("mean absolute error / mean of the reference (floor pixels)")
    ax.set_title("Glass-ball caustic: connections, path tracing and both by MIS")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(dst, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
