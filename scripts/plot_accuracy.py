#!/usr/bin/python3
"""Plots `speclink accuracy`'s CSV: normal RMS error against time per point, one panel per surface
(columns) and noise level (rows), one curve per method and density, points along k, 'auto' starred.

usage: /usr/bin/python3 scripts/plot_accuracy.py accuracy.csv accuracy.png
(`speclink accuracy` runs it; needs matplotlib: the system python, not the pyenv one)
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src, dst):
    with open(src, newline="") as f:
        rows = list(csv.DictReader(f))
    surfaces = list(dict.fromkeys(r["surface"] for r in rows))
    noises = list(dict.fromkeys(r["noise_pct"] for r in rows))
    fig, axes = plt.subplots(len(noises), len(surfaces), squeeze=False,
                             figsize=(3.2 * len(surfaces), 2.8 * len(noises)))
    colors = {"pca": "tab:blue", "jet": "tab:orange", "pcl": "tab:green"}
    for i, noise in enumerate(noises):
        for j, surf in enumerate(surfaces):
            ax = axes[i][j]
            sel = [r for r in rows if r["surface"] == surf and r["noise_pct"] == noise]
            if not sel:  # the raw scans have one noise level (their own)
                ax.axis("off")
                continue
            for method in colors:
                for dens, style in (("uniform", "-"), ("nonuniform", "--"), ("raw", "-")):
                    pts = [r for r in sel if r["method"] == method and r["density"] == dens]
                    fixed = [r for r in pts if r["k"] != "auto"]
                    fixed.sort(key=lambda r: float(r["k"]))
                    if fixed:
                        ax.plot([float(r["us_per_point"]) for r in fixed],
                                [max(float(r["normal_rms_deg"]), 1e-6) for r in fixed], style,
                                marker="o", ms=3, color=colors[method],
                                label=f"{method} {dens}" if (i, j) == (0, 0) else None)
                        for r in fixed:
                            ax.annotate(r["k"], (float(r["us_per_point"]),
                                        max(float(r["normal_rms_deg"]), 1e-6)), fontsize=5)
                    for r in pts:
                        if r["k"] == "auto":
                            ax.plot(float(r["us_per_point"]),
                                    max(float(r["normal_rms_deg"]), 1e-6),
                                    "*", ms=9, color=colors[method])
            ax.set_xscale("log")
            ax.set_yscale("log")
            raw = all(r["density"] == "raw" for r in sel)  # scans: their own noise
            ax.set_title(f"{surf} (raw)" if raw else f"{surf}, noise {noise}%", fontsize=8)
            if raw:
                ax.set_xlabel("us / point", fontsize=7)
            ax.tick_params(which="both", labelsize=6)
            if i == len(noises) - 1:
                ax.set_xlabel("us / point", fontsize=7)
            if j == 0:
                ax.set_ylabel("normal RMS error (deg)", fontsize=7)
    fig.legend(loc="upper right", fontsize=7)
    fig.suptitle("speclink accuracy: error against time (points along k, * = auto)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.93, 0.97))
    fig.savefig(dst, dpi=110)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
