#!/usr/bin/python3
"""The default normals against fixed k on the planes of PCL's camera frames.

Usage: /usr/bin/python3 scripts/bench_kinect_planes.py [BUILD_DIR]

For each bundled frame (data/pcl: milk_cartoon_all_small_clorox, table_scene_mug_stereo_textured,
office1), the largest plane is found by Open3D's RANSAC (1 cm, 2000 iterations, seed 1) and its
inliers are scored against its normal (those with a normal): the RMS and mean angle (unoriented, degrees) of speclink's
jet normals with k auto (the default) and with k = 16, 64, 256 and 512, and the mean k the
default used there. A plane has no curvature: the largest k whose neighbourhoods stay on it is
its best, so the table says how close the default comes on real sensor noise. Needs python3-open3d (scripts/setup.sh installs it)
and the Python module (BUILD_DIR/python, built by make build).
"""
import os
import sys


def main():
    build = sys.argv[1] if len(sys.argv) > 1 else "build"
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    sys.path.insert(0, os.path.join(os.path.abspath(build), "python"))
    import numpy as np
    import open3d as o3d
    import speclink
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    ks = ["auto", 16, 64, 256, 512]
    print("| frame | plane points | " + " | ".join(f"k = {k}" for k in ks) + " |")
    print("|---|---|" + "---|" * len(ks))
    for name in ("milk_cartoon_all_small_clorox", "table_scene_mug_stereo_textured", "office1"):
        cloud = speclink.read_cloud(os.path.join(root, "data", "pcl", name + ".pcd"))
        points = np.asarray(cloud.positions)
        points = points[np.isfinite(points).all(axis=1)]
        o3d.utility.random.seed(1)
        model, inliers = o3d.geometry.PointCloud(
            o3d.utility.Vector3dVector(points)).segment_plane(
                distance_threshold=0.01, ransac_n=3, num_iterations=2000)
        normal = np.array(model[:3]) / np.linalg.norm(model[:3])
        cells = []
        for k in ks:
            e = speclink.estimate_normals(points, k=k, orient="none", threads=2)
            valid = e.valid[inliers]
            n = e.normal[inliers][valid].astype(np.float64)
            err = np.degrees(np.arccos(np.clip(np.abs(n @ normal), 0.0, 1.0)))
            cell = f"{np.sqrt(np.mean(err ** 2)):.2f} / {np.mean(err):.2f}"
            if not valid.all():
                cell += f", {np.count_nonzero(~valid)} without a normal"
            if k == "auto":
                cell += f" (mean k {np.mean(e.k_used[inliers]):.0f})"
            cells.append(cell)
        print(f"| {name} | {len(inliers)} | " + " | ".join(cells) + " |")
    print("\n(RMS / mean angle to the plane's normal, degrees)")


if __name__ == "__main__":
    main()
