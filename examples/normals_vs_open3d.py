#!/usr/bin/python3
"""Normals of a raw scan with speclink and with Open3D, both against a reference surface.

    PYTHONPATH=build/python /usr/bin/python3 examples/normals_vs_open3d.py [SCAN] [--k K]

SCAN defaults to the first Stanford bunny scan (data/stanford-bunny/scans/bun000.ply), whose
frame is the one of the bunny's reconstructed surface (data/stanford-bunny/reconstruction/
bun_zipper.ply): the reference normal of a point is the surface normal at its nearest vertex
(found with speclink.KdTree; vertices no triangle uses have none and are skipped). speclink
estimates with its defaults (jet fit, k chosen per point from the noise and curvature, oriented
towards the scanner) and with a fixed --k (default 30); Open3D with its KNN search over --k
neighbours, turned towards the same scanner. Prints the time of each and the angle between each
normal and the reference. (The reference is a reconstruction from these very scans, so it keeps
some of their noise: small neighbourhoods follow it more closely than speclink's automatic
ones, which smooth the noise away; docs/benchmarks.md, "Raw Stanford scans".)
Needs python3-open3d (scripts/setup.sh installs it).
"""

import argparse
import pathlib
import time

import numpy as np

import speclink

ROOT = pathlib.Path(__file__).resolve().parents[1]


def angles_deg(a, b):
    """Angles between unit normals row by row, in degrees."""
    cos = np.clip(np.einsum("ij,ij->i", a.astype(np.float64), b), -1.0, 1.0)
    return np.degrees(np.arccos(cos))


def summary(name, seconds, angles):
    p50, p90, p99 = np.percentile(angles, [50, 90, 99])
    print(f"{name:17s} {seconds:6.3f} s   median {p50:5.2f} deg, 90% {p90:5.2f} deg, "
          f"99% {p99:6.2f} deg, flipped {np.mean(angles > 90) * 100:.2f} %")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scan", nargs="?", default=ROOT / "data/stanford-bunny/scans/bun000.ply")
    parser.add_argument("--reference", default=ROOT / "data/stanford-bunny/reconstruction/bun_zipper.ply")
    parser.add_argument("--k", type=int, default=30, help="the fixed neighbourhood size (default 30)")
    args = parser.parse_args()

    import open3d as o3d

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)

    cloud = speclink.read_cloud(args.scan)
    points = cloud.positions
    print(f"{args.scan}: {len(cloud)} points, sensor {cloud.sensors[0].kind if cloud.sensors else 'none'}")

    # Reference: the reconstruction's vertex normals, at each point's nearest vertex.
    mesh = o3d.io.read_triangle_mesh(str(args.reference))
    mesh.compute_vertex_normals()
    vertices = np.asarray(mesh.vertices)
    nearest, distance = speclink.KdTree(vertices).knn(points, 1)
    reference = np.asarray(mesh.vertex_normals)[nearest[:, 0]]
    # Points the reconstruction does not cover (or covers far away) have no reference.
    covered = (distance[:, 0] < 2e-3) & (np.linalg.norm(reference, axis=1) > 0.5)

    t0 = time.perf_counter()
    ours = speclink.estimate_normals(cloud)
    ours_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    fixed = speclink.estimate_normals(cloud, k=args.k)
    fixed_s = time.perf_counter() - t0

    o3d_cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(points)))
    t0 = time.perf_counter()
    o3d_cloud.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(args.k))
    o3d_s = time.perf_counter() - t0
    theirs = np.asarray(o3d_cloud.normals)
    # Open3D's normals are unoriented: turn each towards the scanner, as speclink's are.
    sensor = cloud.sensors[0] if cloud.sensors else None
    if sensor is not None and sensor.kind == "direction":
        theirs = np.where((theirs @ sensor.direction)[:, None] < 0, -theirs, theirs)
    elif sensor is not None and sensor.kind == "point":
        theirs = np.where(np.einsum("ij,ij->i", theirs, sensor.origin - points)[:, None] < 0,
                          -theirs, theirs)

    valid = ours.valid & fixed.valid & covered
    print(f"speclink: {ours}; {int(ours.valid.sum())} points with a normal, "
          f"{int(covered.sum())} near the reference surface")
    print(f"{'':17s} time        angle to the reference")
    summary("speclink k=auto", ours_s, angles_deg(ours.normal[valid], reference[valid]))
    summary(f"speclink k={args.k}", fixed_s, angles_deg(fixed.normal[valid], reference[valid]))
    summary(f"Open3D k={args.k}", o3d_s, angles_deg(theirs[valid], reference[valid]))
    curved = ours.status == 0
    print(f"speclink's curvature: mean curvature median {np.median(0.5 * (ours.k1 + ours.k2)[curved]):.1f} "
          f"/ unit length (Open3D estimates none)")


if __name__ == "__main__":
    main()
