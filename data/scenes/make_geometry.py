#!/usr/bin/python3
"""Regenerates the geometry files of the example scenes in this folder (deterministic).

  sphere.obj                 unit icosphere (4 subdivisions: 2562 vertices, 5120 triangles)
                             with exact vertex normals, faces as v//vn
  sphere-cloud.ply           20000 uniform random points on the unit sphere, no normals
  sphere-cloud-normals.ply   20000 other points with their exact outward normals
"""
import os
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def icosphere(subdivisions):
    t = (1.0 + 5 ** 0.5) / 2.0
    verts = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
             (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    verts = [np.array(v, float) / np.linalg.norm(v) for v in verts]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(subdivisions):
        cache = {}

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return np.array(verts), faces


def write_obj(path):
    v, f = icosphere(4)
    with open(path, "w") as out:
        out.write("# unit icosphere, 4 subdivisions (data/scenes/make_geometry.py)\n")
        out.write("o sphere\n")
        for p in v:
            out.write("v %.9f %.9f %.9f\n" % tuple(p))
        for p in v:
            out.write("vn %.9f %.9f %.9f\n" % tuple(p))
        for a, b, c in f:
            out.write("f %d//%d %d//%d %d//%d\n" % (a + 1, a + 1, b + 1, b + 1, c + 1, c + 1))


def sphere_points(n, seed):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, 3))
    return p / np.linalg.norm(p, axis=1, keepdims=True)


def write_ply(path, points, normals=None):
    props = ["x", "y", "z"] + (["nx", "ny", "nz"] if normals is not None else [])
    data = points if normals is None else np.hstack([points, normals])
    header = "ply\nformat binary_little_endian 1.0\n"
    header += "comment unit sphere samples (data/scenes/make_geometry.py)\n"
    header += "element vertex %d\n" % len(points)
    header += "".join("property float %s\n" % p for p in props) + "end_header\n"
    with open(path, "wb") as out:
        out.write(header.encode("ascii"))
        out.write(data.astype("<f4").tobytes())


if __name__ == "__main__":
    write_obj(os.path.join(HERE, "sphere.obj"))
    write_ply(os.path.join(HERE, "sphere-cloud.ply"), sphere_points(20000, 1))
    p = sphere_points(20000, 2)
    write_ply(os.path.join(HERE, "sphere-cloud-normals.ply"), p, p)
