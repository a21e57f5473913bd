#!/usr/bin/python3
"""`speclink normals` with its defaults against Open3D's estimate_normals at k = 64.

Usage: /usr/bin/python3 scripts/bench_default_normals.py [BUILD_DIR] [--rounds N]

On the merged Stanford bunny (data/stanford-bunny/scans/bun.conf, 362,272 points), alternating
the two in each round on the same points and threads (2), so that both see the same load:
speclink's command (read, estimate, orient, write; its own stage times too) and Open3D's
estimate_normals(KDTreeSearchParamKNN(64)) on the positions speclink wrote (tree included). Prints
each round and the ratios of the medians. Needs python3-open3d (scripts/setup.sh installs it).
"""
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

def main():
    args = [a for a in sys.argv[1:]]
    rounds = 3
    if "--rounds" in args:
        i = args.index("--rounds")
        rounds = int(args[i + 1])
        del args[i:i + 2]
    build = args[0] if args else "build"
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    conf = os.path.join(root, "data", "stanford-bunny", "scans", "bun.conf")
    speclink = os.path.join(build, "bin", "speclink")
    os.environ["OMP_NUM_THREADS"] = "2"
    import numpy as np
    import open3d as o3d
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "bunny-normals.ply")
        for r in range(rounds):
            t0 = time.perf_counter()
            run = subprocess.run([speclink, "normals", conf, "-o", out, "--force", "--threads", "2"],
                                 check=True, capture_output=True, text=True)
            command = time.perf_counter() - t0
            stages = dict(re.findall(r"(tree \+ estimate|orient) ([0-9.]+) s", run.stdout))
            mean_k = re.search(r"k=auto \(mean ([0-9.]+)[);]", run.stdout).group(1)
            pcd = o3d.io.read_point_cloud(out)
            points = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(pcd.points)))
            t0 = time.perf_counter()
            points.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(64))
            open3d = time.perf_counter() - t0
            row = (command, float(stages["tree + estimate"]), float(stages["orient"]), open3d)
            rows.append(row)
            print(f"round {r + 1}: speclink normals {row[0]:.3f} s (tree + estimate {row[1]:.3f} s, "
                  f"orient {row[2]:.3f} s, mean k {mean_k}), Open3D k=64 {row[3]:.3f} s "
                  f"({len(points.points)} points)", flush=True)
    med = [statistics.median(r[i] for r in rows) for i in range(4)]
    print(f"medians: command {med[0]:.3f} s, estimate + orient {med[1] + med[2]:.3f} s, "
          f"Open3D {med[3]:.3f} s")
    print(f"ratio to Open3D k=64 (target <= 2): command {med[0] / med[3]:.2f}, "
          f"estimate + orient {(med[1] + med[2]) / med[3]:.2f}")

if __name__ == "__main__":
    main()
