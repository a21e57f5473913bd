#!/usr/bin/env python3
"""Plots what `speclink normals --fill-holes` added: the input points in grey, the points that
fill its holes in red, seen from below and from the side.

usage: plot_fill.py FILLED.ply OUT.png [--up x|y|z]
FILLED.ply is the output of `speclink normals IN -o FILLED.ply --fill-holes` (binary or ascii).
"""
import struct
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TYPES = {"char": "b", "int8": "b", "uchar": "B", "uint8": "B", "short": "h", "int16": "h",
         "ushort": "H", "uint16": "H", "int": "i", "int32": "i", "uint": "I", "uint32": "I",
         "float": "f", "float32": "f", "double": "d", "float64": "d"}


def read_ply(path):
    with open(path, "rb") as f:
        if f.readline().strip() != b"ply":
            sys.exit(f"{path}: not a PLY file")
        fmt, count, props, element = None, 0, [], None
        while True:
            line = f.readline()
            if not line:
                sys.exit(f"{path}: header without end_header")
            words = line.decode("ascii", "replace").split()
            if not words:
                continue
            if words[0] == "format":
                fmt = words[1]
            elif words[0] == "element":
                element = words[1]
                if element == "vertex":
                    count = int(words[2])
            elif words[0] == "property" and element == "vertex":
                if words[1] == "list" or words[1] not in TYPES:
                    sys.exit(f"{path}: vertex property '{' '.join(words[1:])}' not supported")
                props.append((words[2], TYPES[words[1]]))
            elif words[0] == "end_header":
                break
        names = [p[0] for p in props]
        for need in ("x", "y", "z", "filled"):
            if need not in names:
                sys.exit(f"{path}: no '{need}' property (made with --fill-holes?)")
        rows = []
        if fmt == "ascii":
            for _ in range(count):
                rows.append([float(v) for v in f.readline().split()])
        else:
            order = "<" if fmt == "binary_little_endian" else ">"
            st = struct.Struct(order + "".join(p[1] for p in props))
            data = f.read(st.size * count)
            if len(data) < st.size * count:
                sys.exit(f"{path}: {count} vertices announced, the file is shorter")
            rows = [st.unpack_from(data, i * st.size) for i in range(count)]
    ix, iy, iz, ifl = (names.index(n) for n in ("x", "y", "z", "filled"))
    return [(r[ix], r[iy], r[iz], r[ifl] > 0) for r in rows]


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    up = "y"
    if "--up" in sys.argv:
        up = sys.argv[sys.argv.index("--up") + 1]
    pts = read_ply(sys.argv[1])
    a = "xyz".index(up)
    h1, h2 = [k for k in range(3) if k != a]
    scan = [p for p in pts if not p[3]][::4]
    fill = [p for p in pts if p[3]]
    fig, ax = plt.subplots(1, 2, figsize=(12, 5.5))
    for axis, (u, v, title) in zip(ax, [(h1, h2, f"from below ({up} up)"),
                                        (h1, a, "from the side")]):
        # From below, the lowest points are drawn last (on top).
        scan_sorted = sorted(scan, key=lambda p: -p[a]) if v == h2 else scan
        axis.scatter([p[u] for p in scan_sorted], [p[v] for p in scan_sorted], s=0.2,
                     c="0.6", label=f"scan points ({len(pts) - len(fill):,}, 1 in 4 drawn)")
        axis.scatter([p[u] for p in fill], [p[v] for p in fill], s=0.6, c="tab:red",
                     label=f"filled ({len(fill):,})")
        axis.set_aspect("equal")
        axis.set_title(title)
        axis.set_xlabel("xyz"[u])
        axis.set_ylabel("xyz"[v])
    ax[0].legend(loc="upper right", markerscale=10, fontsize=8)
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)
    print(f"wrote {sys.argv[2]}: {len(pts):,} points, {len(fill):,} filled")


if __name__ == "__main__":
    main()
