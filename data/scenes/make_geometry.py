#!/usr/bin/python3
"""Regenerates the geometry files of the example scenes in this folder (deterministic).

  sphere.obj                 unit icosphere (4 subdivisions: 2562 vertices, 5120 triangles)
                             with exact vertex normals, faces as v//vn
  sphere-cloud.ply           20000 uniform random points on the unit sphere, no normals
  sphere-cloud-normals.ply   20000 other points with their exact outward normals
  torus.obj                  torus (major radius 0.7, minor 0.25, axis z, centre at the
                             origin; 64 x 32 quads) with exact vertex normals and texture
                             coordinates (u around the axis, v around the tube)
  cornell-*.obj              a Cornell box 2 x 2 x 2 standing on z = 0 (x, y in [-1, 1], open
                             towards -y), its walls wound to face the inside: floor, ceiling
                             and back (white), left (red), right (green); and a mirror block
                             0.5 x 0.5 x 1.1 turned 20 degrees about z (outward faces)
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


def write_torus(path, major, minor, nu, nv):
    with open(path, "w") as out:
        out.write("# torus R %g r %g, %d x %d quads (data/scenes/make_geometry.py)\n"
                  % (major, minor, nu, nv))
        out.write("o torus\n")
        # (nu + 1) x (nv + 1) vertices: the seams are duplicated so that each face's texture
        # coordinates are continuous; the copies have the same position and normal.
        for i in range(nv + 1):
            b = 2 * np.pi * i / nv
            for j in range(nu + 1):
                a = 2 * np.pi * j / nu
                n = np.array([np.cos(b) * np.cos(a), np.cos(b) * np.sin(a), np.sin(b)])
                c = np.array([major * np.cos(a), major * np.sin(a), 0.0])
                out.write("v %.9f %.9f %.9f\n" % tuple(c + minor * n))
                out.write("vn %.9f %.9f %.9f\n" % tuple(n))
                out.write("vt %.9f %.9f\n" % (j / nu, i / nv))
        for i in range(nv):
            for j in range(nu):
                k = [i * (nu + 1) + j, i * (nu + 1) + j + 1, (i + 1) * (nu + 1) + j + 1,
                     (i + 1) * (nu + 1) + j]
                out.write("f " + " ".join("%d/%d/%d" % (q + 1, q + 1, q + 1) for q in k) + "\n")


def write_quads(path, comment, quads):
    """quads: lists of 4 corners, counter-clockwise about the side the face looks at."""
    with open(path, "w") as out:
        out.write("# %s (data/scenes/make_geometry.py)\n" % comment)
        for q in quads:
            for p in q:
                out.write("v %.9f %.9f %.9f\n" % tuple(p))
        for i in range(len(quads)):
            out.write("f %d %d %d %d\n" % (4 * i + 1, 4 * i + 2, 4 * i + 3, 4 * i + 4))


def box_faces(lo, hi, inward):
    """The six faces of the box [lo, hi], outward (or inward) by their winding."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    faces = {
        "-x": [(x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)],
        "+x": [(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)],
        "-y": [(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)],
        "+y": [(x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)],
        "-z": [(x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0)],
        "+z": [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)],
    }
    if inward:
        faces = {k: v[::-1] for k, v in faces.items()}
    return faces


def write_cornell(here):
    walls = box_faces((-1, -1, 0), (1, 1, 2), inward=True)
    write_quads(os.path.join(here, "cornell-floor.obj"), "Cornell box floor", [walls["-z"]])
    write_quads(os.path.join(here, "cornell-white.obj"), "Cornell box ceiling and back wall",
                [walls["+z"], walls["+y"]])
    write_quads(os.path.join(here, "cornell-red.obj"), "Cornell box left wall", [walls["-x"]])
    write_quads(os.path.join(here, "cornell-green.obj"), "Cornell box right wall", [walls["+x"]])
    block = box_faces((-0.25, -0.25, 0.0), (0.25, 0.25, 1.1), inward=False)
    turn = np.radians(20.0)
    rot = np.array([[np.cos(turn), -np.sin(turn), 0], [np.sin(turn), np.cos(turn), 0], [0, 0, 1]])
    centre = np.array([-0.4, 0.3, 0.0])
    quads = [[rot @ np.array(p, float) + centre for p in q] for q in block.values()]
    write_quads(os.path.join(here, "cornell-mirror-block.obj"), "Cornell box mirror block", quads)


if __name__ == "__main__":
    write_obj(os.path.join(HERE, "sphere.obj"))
    write_ply(os.path.join(HERE, "sphere-cloud.ply"), sphere_points(20000, 1))
    p = sphere_points(20000, 2)
    write_ply(os.path.join(HERE, "sphere-cloud-normals.ply"), p, p)
    write_torus(os.path.join(HERE, "torus.obj"), 0.7, 0.25, 64, 32)
    write_cornell(HERE)
