#!/usr/bin/python3
"""speclink.estimate_normals from Python against `speclink normals`, side by side on one cloud.

    PYTHONPATH=build/python /usr/bin/python3 scripts/bench_python_normals.py \
        [--cli build/bin/speclink] [--points 1000000] [--rounds 3] [--k auto]

The cloud: --points points on a sphere of radius 1 with Gaussian noise of 0.2 % of the radius
(seed 1), written once as a binary PLY into a scratch folder (removed afterwards). Each round runs
the CLI on the PLY and the Python call on the same points (a float64 (N, 3) array in memory), in
alternating order, so that both see the same load on a shared machine.

What is compared: the CLI's own "tree + estimate" plus "orient" times (it prints them; its read
and write are left out) against the wall time of the whole Python call, which also converts the
array, marks what an estimate lacks as NaN and hands the arrays to numpy. The ratio is
Python / CLI per round, and of the medians; the target is <= 1.05.
"""

import argparse
import os
import pathlib
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]


def sphere_points(n, seed=1):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    return p * (1.0 + 0.002 * rng.normal(size=(n, 1)))


def write_ply(path, points):
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(points)}\n"
        "property double x\nproperty double y\nproperty double z\nend_header\n"
    )
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(np.ascontiguousarray(points, dtype="<f8").tobytes())


def cli_seconds(cli, ply, out, k):
    result = subprocess.run(
        [cli, "normals", ply, "-o", out, "--force", "--k", k], capture_output=True, text=True
    )
    if result.returncode != 0:
        sys.exit(f"speclink normals failed:\n{result.stderr}")
    m = re.search(r"tree \+ estimate ([0-9.]+) s, orient ([0-9.]+) s", result.stdout)
    if not m:
        sys.exit(f"speclink normals printed no times:\n{result.stdout}")
    return float(m.group(1)), float(m.group(2))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cli", default=str(ROOT / "build/bin/speclink"))
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--k", default="auto", help="auto or a whole number (default auto)")
    args = parser.parse_args()

    import speclink

    k = args.k if args.k == "auto" else int(args.k)
    points = sphere_points(args.points)
    scratch = pathlib.Path(tempfile.mkdtemp(prefix="speclink-bench-py-"))
    try:
        ply, out = scratch / "cloud.ply", scratch / "normals.ply"
        write_ply(ply, points)
        speclink.estimate_normals(points[:10000], k=k)  # loads the library's code once
        cli_total, py_total, py_library = [], [], []
        for r in range(args.rounds):
            # Odd rounds run the CLI first, even ones Python first: a load that rises or falls
            # through the run weighs on both alike.
            for which in ("cli", "python") if r % 2 == 0 else ("python", "cli"):
                if which == "cli":
                    est, orient = cli_seconds(args.cli, ply, out, args.k)
                    cli_total.append(est + orient)
                else:
                    t0 = time.perf_counter()
                    e = speclink.estimate_normals(points, k=k)
                    py_total.append(time.perf_counter() - t0)
                    py_library.append(e.estimate_seconds + e.orient_seconds)
            print(f"round {r + 1}: CLI tree + estimate + orient {cli_total[-1]:.3f} s | Python "
                  f"call {py_total[-1]:.3f} s (library inside it {py_library[-1]:.3f} s) | "
                  f"ratio {py_total[-1] / cli_total[-1]:.3f}", flush=True)
        cli_m, py_m = statistics.median(cli_total), statistics.median(py_total)
        print(f"{args.points} points, k={args.k}, {os.cpu_count()} cores: median CLI {cli_m:.3f} s, "
              f"median Python {py_m:.3f} s, ratio Python / CLI {py_m / cli_m:.3f} "
              f"(target <= 1.05); Python's overhead around the library "
              f"{statistics.median(t - l for t, l in zip(py_total, py_library)):.3f} s")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
