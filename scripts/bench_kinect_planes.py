#!/usr/bin/python3
"""The default normals against fixed k on the planes of PCL's camera frames.

Usage: /usr/bin/python3 scripts/bench_kinect_planes.py [BUILD_DIR] [--out DIR]

For each bundled frame (data/pcl: milk_cartoon_all_small_clorox, table_scene_mug_stereo_textured,
office1), the largest plane is found by Open3D's RANSAC (1 cm, 2000 iterations, seed 1) and its
inliers are scored against its normal (those with a normal): the RMS and mean angle
(unoriented, degrees) of speclink's jet normals with k auto (the default) and with fixed k, the
mean k the default used there, and the share of its seeds it found on depth levels. A plane has
no curvature: the largest k whose neighbourhoods stay on it is its best, so the table says how
close the default comes on real sensor noise. The interior scores (after the semicolon: the
inliers at least INTERIOR m from every point that is not one) leave out where objects stand on
the plane: RANSAC's 1 cm takes their lowest points for the plane's, whose own normals are not
its. The table (markdown) goes to standard output; with --out, DIR/kinect-planes.csv (every k)
and DIR/kinect-planes.png (RMS against k per frame, the default as a star at its mean k; dashed
and hollow: the interior). Needs python3-open3d (scripts/setup.sh installs it), the Python
module (BUILD_DIR/python, built by make build) and, for the plot, matplotlib.
"""
import argparse
import csv
import os
import sys

FRAMES = ("milk_cartoon_all_small_clorox", "table_scene_mug_stereo_textured", "office1")
TABLE_K = [16, 64, 256, 512]
CURVE_K = [8, 16, 32, 64, 128, 256, 512]
INTERIOR = 0.04


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("build", nargs="?", default="build")
    parser.add_argument("--out", help="folder for kinect-planes.csv and kinect-planes.png")
    args = parser.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    sys.path.insert(0, os.path.join(os.path.abspath(args.build), "python"))
    import numpy as np
    import open3d as o3d
    import speclink
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    ks = ["auto"] + (CURVE_K if args.out else TABLE_K)
    rows = []
    print("| frame | plane points | " + " | ".join(f"k = {k}" for k in ["auto"] + TABLE_K) + " |")
    print("|---|---|" + "---|" * (len(TABLE_K) + 1))
    for name in FRAMES:
        cloud = speclink.read_cloud(os.path.join(root, "data", "pcl", name + ".pcd"))
        points = np.asarray(cloud.positions)
        points = points[np.isfinite(points).all(axis=1)]
        o3d.utility.random.seed(1)
        model, inliers = o3d.geometry.PointCloud(
            o3d.utility.Vector3dVector(points)).segment_plane(
                distance_threshold=0.01, ransac_n=3, num_iterations=2000)
        normal = np.array(model[:3]) / np.linalg.norm(model[:3])
        others = np.ones(len(points), bool)
        others[inliers] = False
        gap = np.asarray(o3d.geometry.PointCloud(
            o3d.utility.Vector3dVector(points[inliers])).compute_point_cloud_distance(
                o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points[others]))))
        interior = gap >= INTERIOR
        cells = {}
        for k in ks:
            e = speclink.estimate_normals(points, k=k, orient="none", threads=2)
            valid = e.valid[inliers]
            n = e.normal[inliers].astype(np.float64)
            err = np.degrees(np.arccos(np.clip(np.abs(n @ normal), 0.0, 1.0)))
            inner = err[valid & interior]
            err = err[valid]
            rms, mean = float(np.sqrt(np.mean(err ** 2))), float(np.mean(err))
            rms_in, mean_in = float(np.sqrt(np.mean(inner ** 2))), float(np.mean(inner))
            mean_k = float(np.mean(e.k_used[inliers]))
            rows.append({"frame": name, "plane_points": len(inliers), "k": k,
                         "mean_k": f"{mean_k:.1f}", "rms_deg": f"{rms:.4f}",
                         "mean_deg": f"{mean:.4f}",
                         "interior_points": int(np.count_nonzero(interior)),
                         "interior_rms_deg": f"{rms_in:.4f}", "interior_mean_deg": f"{mean_in:.4f}",
                         "without_normal": int(np.count_nonzero(~valid)),
                         "depth_levels": f"{e.depth_levels:.3f}"})
            cell = f"{rms:.2f} / {mean:.2f}; {rms_in:.2f} / {mean_in:.2f}"
            if not valid.all():
                cell += f", {np.count_nonzero(~valid)} without a normal"
            if k == "auto":
                cell += f" (mean k {mean_k:.0f}; depth levels at {100 * e.depth_levels:.0f} % of seeds)"
            cells[k] = cell
        print(f"| {name} | {len(inliers)} | "
              + " | ".join(cells.get(k, "") for k in ["auto"] + TABLE_K) + " |")
    print(f"\n(RMS / mean angle to the plane's normal, degrees: all inliers; those >= {INTERIOR} m"
          " from the other points)")
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, "kinect-planes.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        plot(rows, os.path.join(args.out, "kinect-planes.png"))
        print(f"wrote {args.out}/kinect-planes.csv and kinect-planes.png")


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(FRAMES), figsize=(4.2 * len(FRAMES), 3.6))
    for ax, name in zip(axes, FRAMES):
        fixed = [r for r in rows if r["frame"] == name and r["k"] != "auto"]
        auto = next(r for r in rows if r["frame"] == name and r["k"] == "auto")
        ax.plot([r["k"] for r in fixed], [float(r["rms_deg"]) for r in fixed], "o-",
                label="fixed k")
        ax.plot([float(auto["mean_k"])], [float(auto["rms_deg"])], "*", markersize=14,
                label="default (at its mean k)")
        ax.plot([r["k"] for r in fixed], [float(r["interior_rms_deg"]) for r in fixed], "s--",
                color="C0", alpha=0.6, markersize=4, label=f"fixed k, interior (>= {INTERIOR} m)")
        ax.plot([float(auto["mean_k"])], [float(auto["interior_rms_deg"])], "*", color="C1",
                markersize=14, fillstyle="none", label="default, interior")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("k")
        ax.set_title(f"{name.split('_')[0]}: {auto['plane_points']} plane points", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("RMS angle to the plane's normal (deg)")
    axes[0].legend(fontsize=8)
    fig.suptitle("PCL's camera frames: the largest plane's normals, the default against fixed k",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
