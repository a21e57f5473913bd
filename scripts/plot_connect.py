#!/usr/bin/env python3
"""Plots connect_bench's CSV: success rate against microseconds per successful solve, one
marker per scene / representation / solver, lm (with and without its model step) and gd side
by side (log time axis)."""
import csv
import sys

import matplotlib
import matplotlib.colors

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src, dst):
    rows = list(csv.DictReader(open(src)))
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(15, 5))
    markers = {"analytic": "o", "mesh": "s", "cloud": "^", "quad+map": "D"}
    scenes = sorted({r["scene"] for r in rows})
    colors = {s: f"C{i}" for i, s in enumerate(scenes)}
    for r in rows:
        us = float(r["us_per_success"])
        if us <= 0 or r["solver"] == "lm(coarse disks)":  # the renderer's variant: see connect.md
            continue
        face = {"lm": colors[r["scene"]],
                "lm(no model step)": matplotlib.colors.to_rgba(colors[r["scene"]], 0.3)}.get(
                    r["solver"], "none")
        ax.scatter(us, 100 * float(r["success_rate"]), marker=markers.get(r["representation"], "x"),
                   facecolors=face, edgecolors=colors[r["scene"]], s=60)
        bx.scatter(int(r["median_iterations"]), 100 * float(r["success_rate"]),
                   marker=markers.get(r["representation"], "x"), facecolors=face,
                   edgecolors=colors[r["scene"]], s=60)
    for a, label in ((ax, "microseconds per successful solve (1 thread)"),
                     (bx, "median iterations (steps taken) per successful solve")):
        a.set_xscale("log")
        a.set_xlabel(label)
        a.set_ylabel("success among seeds reaching a caster (%)")
        a.grid(True, which="both", alpha=0.3)
    handles = [plt.Line2D([], [], color=colors[s], marker="o", ls="", label=s) for s in scenes]
    handles += [plt.Line2D([], [], color="k", marker=m, ls="", label=k, mfc="none")
                for k, m in markers.items()]
    handles += [plt.Line2D([], [], color="k", marker="o", ls="", label="lm (filled)"),
                plt.Line2D([], [], color="k", marker="o", ls="", mfc=(0, 0, 0, 0.3),
                           label="lm without the model step (light)"),
                plt.Line2D([], [], color="k", marker="o", ls="", mfc="none",
                           label="gd (hollow)")]
    bx.legend(handles=handles, fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.suptitle("speclink connect: lm vs the thesis's gd")
    fig.tight_layout()
    fig.savefig(dst, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
