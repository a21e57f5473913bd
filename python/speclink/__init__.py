"""speclink from Python: point clouds, normals, KD-trees, specular connections and caustic renders.

Arrays go in and out as numpy arrays: positions float64 (N, 3), normals float32 (N, 3), images
float32 (H, W, 3) linear RGB. What the library returns is handed to numpy without a copy; a
Cloud's arrays are read-only views of the cloud (``np.array(cloud.positions)`` for a copy you
may change). Point arrays passed in may be any real dtype and any layout (strided, Fortran
order); they are copied into the library's own layout once.

Errors carry the library's message, the one ``speclink COMMAND`` prints:

- ``speclink.FileError`` (a ``speclink.Error``, a ``RuntimeError``): a file or scene that cannot
  be read, as "FILE: WHERE: WHAT", with attributes ``file``, ``where`` and ``message``;
- ``speclink.Error``: other failures of the library;
- ``ValueError`` / ``TypeError``: arguments out of range or of the wrong kind (non-finite
  points, wrong shapes or dtypes, empty arrays), naming the argument.

The long calls (reading, estimating, building trees, loading scenes, connecting, rendering)
release the GIL and use every core, or ``threads`` of them.
"""

import errno as _errno
import json as _json
import os as _os
import warnings as _warnings

import numpy as _np

from . import _speclink
from ._speclink import Cloud, Error, FileError, KdTree, Scan, Scene, Sensor

__version__ = _speclink.__version__

# The compiled types are speclink's, wherever they are shown (repr, tracebacks, help).
for _type in (Cloud, Error, FileError, KdTree, Scan, Scene, Sensor):
    _type.__module__ = __name__
del _type

__all__ = [
    "Cloud",
    "Error",
    "FileError",
    "KdTree",
    "Path",
    "ReadWarning",
    "Scan",
    "Scene",
    "Sensor",
    "SurfaceEstimates",
    "connect",
    "estimate_normals",
    "load_scene",
    "read_cloud",
    "read_exr",
    "render",
    "write_exr",
]


class ReadWarning(UserWarning):
    """What a reader says about a file it read nonetheless ("FILE: WHERE: WHAT")."""


def read_cloud(path, *, reject_nonfinite=False, columns=None):
    """Reads a point cloud: PLY, PCD, LAS, XYZ/CSV/PTS text or a Stanford .conf of scans.

    The format is chosen by the file's content, then its extension. Points with non-finite
    coordinates are dropped and counted (``cloud.nonfinite_dropped``); with ``reject_nonfinite``
    the read fails instead. ``columns`` names the columns of a text cloud, as ``speclink info
    --columns`` does (e.g. ``["x", "y", "z", "intensity"]``). The reader's warnings are issued as
    ``speclink.ReadWarning``s and kept in ``cloud.source["warnings"]``.

    Returns a Cloud: ``positions`` float64 (N, 3); ``normals`` float32 (N, 3) or None;
    ``channels`` {name: float64 (N,)}; ``grid`` int32 (height, width) of point indices (-1:
    no point) for organized clouds, else None; ``scans`` and ``sensors`` (one per scan) and
    ``scan_of_point``; ``source`` (format, encoding, warnings, ...).
    """
    cloud = _speclink.read_cloud(
        _os.fspath(path), reject_nonfinite=_flag(reject_nonfinite, "reject_nonfinite"),
        columns=[] if columns is None else _names(columns, "columns", "column names"),
    )
    source = cloud.source
    for w in source["warnings"]:
        _warnings.warn(w, ReadWarning, stacklevel=2)
    if source["warnings_dropped"]:
        _warnings.warn(
            f"... and {source['warnings_dropped']} more", ReadWarning, stacklevel=2
        )
    return cloud


def _whole(value, name, lo, hi):
    if isinstance(value, bool) or not isinstance(value, (int, _np.integer)):
        raise TypeError(f"{name}: expected a whole number, got {value!r}")
    if not lo <= value <= hi:
        raise ValueError(f"{name}: {value}, expected {lo} .. {hi}")
    return int(value)


def _number(value, name):
    if isinstance(value, bool) or not isinstance(value, (int, float, _np.integer, _np.floating)):
        raise TypeError(f"{name}: expected a number, got {value!r}")
    return float(value)


def _text(value, name, choices):
    if not isinstance(value, str):
        raise TypeError(f"{name}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def _scene(value):
    if not isinstance(value, Scene):
        raise TypeError(f"scene: expected a Scene (speclink.load_scene(path)), got {value!r}")
    return value


def _flag(value, name):
    if not isinstance(value, (bool, _np.bool_)):
        raise TypeError(f"{name}: expected True or False, got {value!r}")
    return bool(value)


def _names(value, name, what="object names"):
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name}: expected a list of {what}, got the string {value!r} "
                        f"(write [{value!r}])")
    try:
        items = list(value)
    except TypeError:
        raise TypeError(f"{name}: expected a list of {what}, got {value!r}") from None
    for c in items:
        if not isinstance(c, str):
            raise TypeError(f"{name}: expected {what} (strings), got {c!r}")
    return items


class SurfaceEstimates:
    """Per-point estimates of ``estimate_normals``, numpy arrays of N rows each.

    ``normal`` float32 (N, 3): unit normals, NaN where the point has none (``valid`` False).
    ``variation`` float32 (N,): PCA surface variation l0 / (l0 + l1 + l2) ("curvature" in the
    CLI's PLY), NaN without a normal.
    ``k1``, ``k2`` float32 (N,), k1 >= k2: principal curvatures (jet only, else None), NaN
    unless ``status`` is 0; positive where the surface bends away from the normal's side (an
    outward sphere of radius r: 1 / r). ``dir1`` float32 (N, 3): the direction of k1.
    ``shape`` float32 (N, 6): the shape operator S = dn/dx as xx xy xz yy yz zz.
    ``status`` uint8 (N,): 0 ok, 1 too few neighbours, 2 coincident points, 3 collinear,
    4 ill-conditioned fit (normal kept, no curvature). ``k_used`` uint16 (N,): neighbours used.
    ``depth_levels``: with k "auto" and the jet, the share of the scale selection's seeds whose
    neighbourhood lies on a few depth levels (a depth camera's quantized z), else 0.
    ``refit``: with k "auto", the points fitted again over more neighbours because those at
    their own size lay on a line, else 0.
    ``counts``: points per status; ``orient``: the orientation used ("sensor", "viewpoint",
    "mst", "outward", "none"), with ``flipped`` and ``unoriented`` counts;
    ``estimate_seconds`` and ``orient_seconds``: the library's time for each step.
    """

    __slots__ = (
        "method", "normal", "variation", "k1", "k2", "dir1", "shape", "status", "k_used",
        "counts", "mean_k", "depth_levels", "refit", "orient", "flipped", "unoriented", "components",
        "estimate_seconds", "orient_seconds",
    )

    STATUS = ("ok", "too few neighbours", "coincident points", "collinear points",
              "ill-conditioned fit")

    def __init__(self, fields):
        for name in self.__slots__:
            setattr(self, name, fields[name])

    def __len__(self):
        return len(self.status)

    @property
    def valid(self):
        """bool (N,): the point has a normal (status ok or ill-conditioned fit)."""
        return (self.status == 0) | (self.status == 4)

    def __repr__(self):
        bad = len(self) - int(self.counts[0]) - int(self.counts[4])
        return (f"SurfaceEstimates({len(self)} points, {self.method}, mean k {self.mean_k:.1f}, "
                f"{bad} without a normal, orient {self.orient})")


def estimate_normals(points, k="auto", method="jet", orient="auto", *, radius=0.0,
                     orient_k=10, threads=0):
    """Normals, curvature and shape operators of a point cloud, as ``speclink normals``.

    ``points``: a Cloud (from read_cloud; its sensors can orient the normals) or an (N, 3) array.
    ``k``: neighbourhood size including the point (3 .. 65535), or "auto": chosen per point from
    the local noise, curvature and density.
    ``method``: "jet" (PCA refined by a quadric fit, with curvature) or "pca" (no curvature).
    ``orient``: "auto" (towards the sensors when the cloud knows them, else towards the origin
    when the cloud is a camera's view from there, else outward), "sensor", "mst" (propagation
    over a spanning tree of ``orient_k`` neighbours), "outward", "none" (canonical hemisphere
    n.z > 0), or a viewpoint (x, y, z) the normals face.
    ``radius``: > 0 leaves out neighbours farther than it.
    ``threads``: worker threads (0: all cores); the results do not depend on it.

    Returns SurfaceEstimates. Points at one position count as one neighbour and share one
    estimate.
    """
    if isinstance(k, str):
        if k != "auto":
            raise ValueError(f"k: {k!r}, expected 'auto' or a whole number 3 .. 65535")
        k_value = 0
    else:
        k_value = _whole(k, "k", 3, 65535)
    method = _text(method, "method", ("jet", "pca"))
    viewpoint = None
    if isinstance(orient, str):
        if orient == "viewpoint":
            raise ValueError("orient: give the viewpoint itself, orient=(x, y, z)")
    else:
        viewpoint, orient = orient, "viewpoint"
    radius = _number(radius, "radius")
    if not (radius >= 0 and _np.isfinite(radius)):
        raise ValueError(f"radius: {radius}, expected a distance >= 0")
    fields = _speclink.estimate_normals(
        points, k=k_value, method=method, orient=orient, viewpoint=viewpoint, radius=radius,
        orient_k=_whole(orient_k, "orient_k", 1, 1024), threads=_whole(threads, "threads", 0, 4096),
    )
    return SurfaceEstimates(fields)


def load_scene(scene, *, base_dir=None):
    """Loads a scene (docs/scene-format.md) into a Scene ready to connect and render.

    ``scene``: the path of a scene JSON file (relative paths inside it are resolved against its
    directory), or the scene itself as a dict (relative paths resolved against ``base_dir``,
    default the current directory). Every problem is a speclink.FileError naming the JSON
    pointer of the offending value ("scene.json: /objects/2/radius: expected a positive number,
    got -1").

    The Scene has ``log`` (what was built, one line per object), ``objects``, ``materials``,
    ``lights``, ``camera`` (a dict, or None), ``bounds`` and ``scale`` (its diagonal).
    """
    if isinstance(scene, dict):
        try:
            text = _json.dumps(scene, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise ValueError(f"scene: the dict is not JSON: {e}") from None
        base = _os.fspath(base_dir) if base_dir is not None else _os.getcwd()
        return _speclink.load_scene_string(text, base_dir=base, name="<scene dict>")
    if base_dir is not None:
        raise ValueError("base_dir: only for a scene given as a dict")
    return _speclink.load_scene(_os.fspath(scene))


class Path:
    """One specular connection found by ``connect``.

    ``vertices`` float64 (M, 3) and ``normals`` (M, 3): the specular vertices from x0 to the
    target, with the surface normal at each; ``objects`` and ``events`` ("reflect",
    "refract-in", "refract-out", "tir", "fresnel-reflect") per vertex, joined in ``signature``;
    ``direction``: the unit direction leaving x0; ``residual``: the distance by which the path
    misses the target (``residual_relative``: over the scene's size); ``geometry_term``:
    1 / |det J_perp| per steradian at x0, the factor a renderer weighs the path by
    (``jacobian_det`` is the determinant itself); ``found``: the converged seeds that found it.
    ``polyline``: (M + 2, 3), x0, the vertices, then the target.
    """

    __slots__ = (
        "signature", "objects", "events", "primitives", "x0", "target", "direction", "vertices",
        "normals", "residual", "residual_relative", "iterations", "evaluations", "found",
        "jacobian_det", "geometry_term", "final_direction",
    )

    def __init__(self, fields):
        for name in self.__slots__:
            setattr(self, name, fields[name])

    @property
    def polyline(self):
        return _np.vstack([self.x0, self.vertices, self.target])

    def __repr__(self):
        return (f"Path({self.signature}, residual {self.residual:.3g}, "
                f"geometry term {self.geometry_term:.6g})")


_CONNECT = _speclink.connect_defaults


def connect(scene, x0, target=None, *, light=None, bounces=_CONNECT["bounces"],
            seeds=_CONNECT["seeds"], seed=_CONNECT["seed"], solver=_CONNECT["solver"],
            tolerance=_CONNECT["tolerance"], loss=_CONNECT["loss"], tir=_CONNECT["tir"],
            fresnel=_CONNECT["fresnel"], casters=None):
    """Specular paths from x0 to a target through the scene's mirrors and glass.

    As ``speclink connect``: ``seeds`` random seeds aimed at the specular objects for each
    number of events 1 .. ``bounces`` (a path ends at the target, whatever lies beyond it), each
    solved by ``solver`` ("lm": Gauss-Newton in a trust region; "gd": the thesis's descent) to
    ``tolerance`` times the scene's diagonal; the distinct solutions are returned as Paths.
    ``target``: a point (x, y, z); default the scene's only light (``light=N``: light N's
    centre). ``loss``: "last" (the last segment's closest point) or "min" (the closest of all
    segments). ``tir``: whether total internal reflection continues a path. ``fresnel``: also
    the paths that reflect off glass where they could refract. ``casters``: names of the only
    objects that may carry specular vertices.
    """
    paths = _speclink.connect(
        _scene(scene), x0, target,
        light=None if light is None else _whole(light, "light", 0, 1_000_000),
        bounces=_whole(bounces, "bounces", 1, 64), seeds=_whole(seeds, "seeds", 1, 10_000_000),
        seed=_whole(seed, "seed", 0, 2**63 - 1), solver=_text(solver, "solver", ("lm", "gd")),
        tolerance=_number(tolerance, "tolerance"), loss=_text(loss, "loss", ("last", "min")),
        tir=_flag(tir, "tir"), fresnel=_flag(fresnel, "fresnel"),
        casters=None if casters is None else _names(casters, "casters"),
    )
    return [Path(p) for p in paths]


_RENDER = _speclink.render_defaults


def render(scene, samples=_RENDER["samples"], *, seed=_RENDER["seed"],
           caustics=_RENDER["caustics"], light_paths="auto",
           environment_paths=_RENDER["environment_paths"],
           light_image_samples=_RENDER["light_image_samples"], width=None, height=None, threads=0,
           progress=None):
    """Renders the scene's camera view with caustics, as ``speclink render``.

    Returns float32 (H, W, 3) linear RGB radiance, the top row first (what the CLI writes as
    OpenEXR). ``samples``: camera samples per pixel. ``seed``: the image is the same for a seed,
    whatever the thread count. ``caustics``: "mis" (connections and path tracing weighted by
    the balance heuristic), "connect", "path-trace" or "none". ``light_paths``: "auto" (a pilot
    picks light tracing or the camera-side technique per light and tile), or R: R x samples x
    pixels photons per light, light tracing everywhere the camera sees directly (0: off).
    ``environment_paths``: with an "environment" in the scene, cosine-sampled paths per diffuse
    vertex beside one sky sample, followed through mirrors and glass for the sky's caustics.
    ``light_image_samples``: the lights seen through mirrors and glass, solved from the eye to
    this many points of each sphere or quad light per sample per pixel (0: the camera paths
    alone). ``width``, ``height``: override the camera's image size. ``progress``: called as
    ``progress(phase, done, total)`` with phase "light_paths" (photon blocks) then "rows";
    an exception it raises stops the render and is raised here, as is Ctrl-C.
    """
    if isinstance(light_paths, str):
        if light_paths != "auto":
            raise ValueError(f"light_paths: {light_paths!r}, expected 'auto' or a number >= 0")
        light_paths = _speclink.auto_light_paths
    else:
        light_paths = _number(light_paths, "light_paths")
        if not 0 <= light_paths <= 1e6:
            raise ValueError(f"light_paths: {light_paths}, expected 'auto' or a number in [0, 1e6]")
    return _speclink.render(
        _scene(scene), samples=_whole(samples, "samples", 1, 1_000_000),
        seed=_whole(seed, "seed", 0, 2**63 - 1),
        caustics=_text(caustics, "caustics", ("mis", "connect", "path-trace", "none")),
        light_paths=light_paths,
        environment_paths=_whole(environment_paths, "environment_paths", 1, 1024),
        light_image_samples=_whole(light_image_samples, "light_image_samples", 0, 65536),
        width=0 if width is None else _whole(width, "width", 1, 16384),
        height=0 if height is None else _whole(height, "height", 1, 16384),
        threads=_whole(threads, "threads", 0, 4096), progress=progress,
    )


def write_exr(path, image, *, overwrite=False):
    """Writes an (H, W, 3) linear-RGB image as OpenEXR (float R, G, B; what ``speclink render``
    writes). Any real dtype; stored as float32. An existing file (or a link to one) is a
    FileExistsError unless ``overwrite`` is True, a directory an IsADirectoryError; the file
    appears whole or not at all (written beside it, then renamed over the path)."""
    path = _os.fspath(path)
    if _os.path.isdir(path):
        raise IsADirectoryError(_errno.EISDIR, "is a directory, expected a file path", path)
    if not _flag(overwrite, "overwrite") and _os.path.exists(path):
        raise FileExistsError(_errno.EEXIST, "exists; pass overwrite=True to replace it", path)
    _speclink.write_exr(path, image)


def read_exr(path):
    """Reads the R, G, B channels of an OpenEXR file as float32 (H, W, 3) (missing channels read
    as 0). A file OpenEXR cannot read is a speclink.FileError."""
    return _speclink.read_exr(_os.fspath(path))
