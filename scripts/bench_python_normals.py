#!/usr/bin/python3
"""speclink.estimate_normals from Python against `speclink normals`, side by side on one cloud.

    PYTHONPATH=build/python /usr/bin/python3 scripts/bench_python_normals.py \
        [--cli build/bin/speclink] [--points 1000000] [--rounds 3] [--k auto] [--threads N]

The cloud: --points points on a sphere of radius 1 with Gaussian noise of 0.2 % of the radius
(seed 1), written once as a binary PLY into a scratch folder (removed afterwards). Each round runs
the CLI on the PLY and the Python call on the same points (a float64 (N, 3) array in memory), in
alternating order, so that both see the same load on a shared machine.

What is compared: the CLI's own "tree + estimate" plus "orient" times (it prints them; its read
and write are left out) against the wall time of the whole Python call, which also converts the
array, marks what an estimate lacks as NaN and hands the arrays to numpy. The ratio is
Python / CLI per round, and of the medians; the target is <= 1.05. On a loaded machine the wall
times swing by 2x from run to run, so the CPU times (user + system, all threads) are printed too:
the Python call's against the CLI process's, whose read and write are bracketed (see below).
"""

import argparse
import os
import pathlib
import re
import resource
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


def cpu_seconds(who):
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


def run_cli(cli, ply, out, k, threads):
    """The CLI's wall time of tree + estimate + orient, its whole process's CPU time, and its
    read + write wall time."""
    c0 = cpu_seconds(resource.RUSAGE_CHILDREN)
    result = subprocess.run(
        [cli, "normals", ply, "-o", out, "--force", "--k", k, "--threads", str(threads)],
        capture_output=True, text=True,
    )
    cpu = cpu_seconds(resource.RUSAGE_CHILDREN) - c0
    if result.returncode != 0:
        sys.exit(f"speclink normals failed:\n{result.stderr}")
    m = re.search(r"read ([0-9.]+) s, tree \+ estimate ([0-9.]+) s, orient ([0-9.]+) s, "
                  r"write ([0-9.]+) s", result.stdout)
    if not m:
        sys.exit(f"speclink normals printed no times:\n{result.stdout}")
    read, est, orient, write = map(float, m.groups())
    return est + orient, cpu, read + write


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cli", default=str(ROOT / "build/bin/speclink"))
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--k", default="auto", help="auto or a whole number (default auto)")
    parser.add_argument("--threads", type=int, default=0, help="threads of each (0: all cores)")
    args = parser.parse_args()

    import speclink

    k = args.k if args.k == "auto" else int(args.k)
    points = sphere_points(args.points)
    scratch = pathlib.Path(tempfile.mkdtemp(prefix="speclink-bench-py-"))
    try:
        ply, out = scratch / "cloud.ply", scratch / "normals.ply"
        write_ply(ply, points)
        speclink.estimate_normals(points[:10000], k=k)  # loads the library's code once
        cli_wall, cli_cpu, cli_io, py_wall, py_cpu, py_library = [], [], [], [], [], []
        for r in range(args.rounds):
            # Odd rounds run the CLI first, even ones Python first: a load that rises or falls
            # through the run weighs on both alike.
            for which in ("cli", "python") if r % 2 == 0 else ("python", "cli"):
                if which == "cli":
                    wall, cpu, io = run_cli(args.cli, ply, out, args.k, args.threads)
                    cli_wall.append(wall)
                    cli_cpu.append(cpu)
                    cli_io.append(io)
                else:
                    c0, t0 = cpu_seconds(resource.RUSAGE_SELF), time.perf_counter()
                    e = speclink.estimate_normals(points, k=k, threads=args.threads)
                    py_wall.append(time.perf_counter() - t0)
                    py_cpu.append(cpu_seconds(resource.RUSAGE_SELF) - c0)
                    py_library.append(e.estimate_seconds + e.orient_seconds)
            print(f"round {r + 1}: wall: CLI tree + estimate + orient {cli_wall[-1]:.3f} s, "
                  f"Python call {py_wall[-1]:.3f} s (library inside it {py_library[-1]:.3f} s), "
                  f"ratio {py_wall[-1] / cli_wall[-1]:.3f} | CPU: CLI process {cli_cpu[-1]:.2f} s "
                  f"(read + write {cli_io[-1]:.2f} s wall), Python call {py_cpu[-1]:.2f} s",
                  flush=True)
        med = statistics.median
        print(f"{args.points} points, k={args.k}, {args.threads or os.cpu_count()} threads, "
              f"{args.rounds} rounds:")
        print(f"  wall: median CLI {med(cli_wall):.3f} s, median Python {med(py_wall):.3f} s, "
              f"ratio {med(py_wall) / med(cli_wall):.3f}; median of the rounds' ratios "
              f"{med(p / c for p, c in zip(py_wall, cli_wall)):.3f} (target <= 1.05)")
        # The CLI's CPU time includes its read and write: over the whole process the ratio leans
        # towards Python; less their wall time (>= their CPU time, one thread), against it.
        low = med(py_cpu) / med(cli_cpu)
        high = med(py_cpu) / med(c - io for c, io in zip(cli_cpu, cli_io))
        print(f"  CPU: median CLI process {med(cli_cpu):.2f} s, median Python call "
              f"{med(py_cpu):.2f} s: ratio between {low:.3f} and {high:.3f}")
        print(f"  Python's wall time around the library's: median "
              f"{med(t - l for t, l in zip(py_wall, py_library)):.3f} s")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
