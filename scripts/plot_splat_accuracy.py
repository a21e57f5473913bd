#!/usr/bin/python3
"""Plots tests/bench/splat_accuracy_bench.cpp's CSV: error against time per ray, one point per N.

usage: /usr/bin/python3 scripts/plot_splat_accuracy.py splat_accuracy.csv docs/plots/splat_accuracy.png
(needs matplotlib: the system python, not the pyenv one)
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src, dst):
    with open(src, newline="") as f:
        all_rows = [{k: (v if k == "surface" else float(v)) for k, v in r.items()}
                    for r in csv.DictReader(f)]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    colours = {"smooth": ("tab:blue", "tab:cyan"), "disks": ("tab:red", "tab:orange")}
    for surface in ("smooth", "disks"):
        rows = [r for r in all_rows if r.get("surface", "disks") == surface]
        if not rows:
            continue
        t = [r["ns_per_ray"] for r in rows]
        for (key, name), c in zip((("dist", "to the sphere"), ("hit", "to the analytic hit")),
                                  colours[surface]):
            a.loglog(t, [r[key + "_rms"] for r in rows], "o-", color=c,
                     label=f"{surface}: RMS {name}")
            a.loglog(t, [r[key + "_max"] for r in rows], "s:", color=c,
                     label=f"{surface}: max {name}")
        c = colours[surface][0]
        b.loglog(t, [r["normal_rms_deg"] for r in rows], "o-", color=c, label=f"{surface}: RMS")
        b.loglog(t, [r["normal_max_deg"] for r in rows], "s:", color=c, label=f"{surface}: max")
    rows = all_rows
    a.set_xlabel("time per closest-hit ray (ns, 1 thread)")
    a.set_ylabel("hit-position error (sphere radius 1)")
    a.legend(fontsize=8)
    b.set_xlabel("time per closest-hit ray (ns, 1 thread)")
    b.set_ylabel("shading-normal error (degrees)")
    b.legend(fontsize=8)
    for ax, key in ((a, "dist_rms"), (b, "normal_rms_deg")):
        for r in rows:
            ax.annotate(f"{int(r['n']):.0e}".replace("e+0", "e"), (r["ns_per_ray"], r[key]),
                        textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("Splats on a sampled unit sphere (jet normals k=20): error against time")
    fig.tight_layout()
    fig.savefig(dst, dpi=110)
    print("wrote", dst)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
