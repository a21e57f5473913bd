"""speclink.estimate_normals: analytic surfaces, the CLI's output, and bad input."""

import numpy as np
import pytest

import speclink
from conftest import fibonacci_sphere, run_cli


def test_sphere_jet_normals_and_curvature_are_exact_to_sampling():
    radius = 2.0
    p = fibonacci_sphere(5000, radius, centre=(1.0, -2.0, 0.5))
    e = speclink.estimate_normals(p, k=16, method="jet", orient="outward")
    assert len(e) == 5000 and e.counts[0] == 5000 and e.valid.all()
    assert e.normal.dtype == np.float32 and e.normal.shape == (5000, 3)
    radial = (p - (1.0, -2.0, 0.5)) / radius
    cos = np.einsum("ij,ij->i", e.normal.astype(np.float64), radial)
    assert cos.min() > np.cos(np.radians(0.5))
    # Outward normals: k1 = k2 = +1 / r (cloud/local_fit.h's sign convention).
    np.testing.assert_allclose(e.k1, 1.0 / radius, rtol=0.02)
    np.testing.assert_allclose(e.k2, 1.0 / radius, rtol=0.02)
    assert (e.k1 >= e.k2).all()
    assert e.shape.shape == (5000, 6) and e.dir1.shape == (5000, 3)
    assert e.k_used.dtype == np.uint16 and (e.k_used == 16).all()
    assert e.orient == "outward" and e.unoriented == 0
    # Inward flips the normal and the curvature's sign.
    inward = speclink.estimate_normals(p, k=16, orient=(1.0, -2.0, 0.5))
    np.testing.assert_array_equal(inward.normal, -e.normal)
    np.testing.assert_allclose(inward.k1, -e.k2, rtol=1e-6)


def test_pca_has_no_curvature():
    e = speclink.estimate_normals(fibonacci_sphere(2000), k=12, method="pca", orient="none")
    assert e.k1 is None and e.k2 is None and e.dir1 is None and e.shape is None
    # Canonical hemisphere without orientation.
    assert (e.normal[:, 2] >= 0).all()
    assert e.orient == "none"


def test_results_own_their_memory_without_copies():
    e = speclink.estimate_normals(fibonacci_sphere(500), k=10)
    for a in (e.normal, e.variation, e.k1, e.k2, e.status, e.k_used):
        assert not a.flags.owndata and a.base is not None  # the library's vector, not a copy
        assert a.flags.writeable and a.flags.c_contiguous


def test_matches_the_cli_bit_for_bit(data_dir, scratch):
    src = data_dir / "stanford-bunny/scans/bun000.ply"
    out = scratch / "normals.ply"
    run_cli("normals", src, "-o", out, "--k", "auto", "--method", "jet")
    cli = speclink.read_cloud(out)
    e = speclink.estimate_normals(speclink.read_cloud(src))
    assert e.orient == "sensor"
    np.testing.assert_array_equal(e.normal, cli.normals)
    for name, ours in (("curvature", e.variation), ("k1", e.k1), ("k2", e.k2),
                       ("status", e.status), ("valid", e.valid)):
        np.testing.assert_array_equal(ours.astype(np.float64), cli.channels[name], err_msg=name)


def test_depth_levels_share_of_a_quantized_depth_frame():
    # A camera at the origin looking along +z at the plane z = 1 + 0.3 x + 0.4 y, its depth
    # rounded to 2 mm steps (a depth camera's quantized depth) or kept exact.
    v, u = np.mgrid[0:200, 0:200]
    rays = np.stack([(u.ravel() - 99.5) / 285.0, (v.ravel() - 99.5) / 285.0,
                     np.ones(u.size)], axis=1)
    depth = 1.0 / (1.0 - 0.3 * rays[:, 0] - 0.4 * rays[:, 1])
    levels = rays * (np.round(depth / 0.002) * 0.002)[:, None]
    assert speclink.estimate_normals(levels, orient="none").depth_levels > 0.9
    assert speclink.estimate_normals(levels, k=16, orient="none").depth_levels == 0.0
    exact = rays * depth[:, None]
    assert speclink.estimate_normals(exact, orient="none").depth_levels == 0.0
    assert speclink.estimate_normals(fibonacci_sphere(3000), orient="none").depth_levels == 0.0


def test_refit_counts_neighbourhoods_on_a_line():
    # A clean cylinder of radius 1 around z (automatic sizes: small) and a dense row along one of
    # its straight lines: the row's 8 nearest lie on a line, so the default fits them again over
    # more, and every row point gets the cylinder's normal there, (1, 0, 0).
    rng = np.random.default_rng(3)
    phi = rng.uniform(0, 2 * np.pi, 20000)
    z = rng.uniform(-1, 1, 20000)
    cylinder = np.stack([np.cos(phi), np.sin(phi), z], axis=1)
    row = np.stack([np.ones(60), np.zeros(60), -0.03 + 0.001 * np.arange(60)], axis=1)
    e = speclink.estimate_normals(np.vstack([cylinder, row]), orient="none")
    assert e.refit > 0
    assert np.all(e.valid[20000:])
    assert np.all(np.abs(e.normal[20000:, 0]) > 0.999)
    assert speclink.estimate_normals(np.vstack([cylinder, row]), k=8, orient="none").refit == 0


def test_invalid_estimates_are_nan_with_a_status():
    # Points on a line: no normal anywhere.
    line = np.stack([np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)], axis=1)
    e = speclink.estimate_normals(line, k=8, orient="none")
    assert (e.status == 3).all() and e.counts[3] == 50
    assert not e.valid.any()
    assert np.isnan(e.normal).all() and np.isnan(e.variation).all() and np.isnan(e.k1).all()


def test_any_layout_and_real_dtype_gives_the_same_estimate():
    rng = np.random.default_rng(3)
    base = fibonacci_sphere(3000)
    expected = speclink.estimate_normals(base, k=12)
    strided = np.zeros((3000, 6))
    strided[:, ::2] = base
    variants = {
        "strided columns": strided[:, ::2],
        "fortran": np.asfortranarray(base),
        "reversed rows": base[::-1][::-1],
        "list": base.tolist(),
    }
    for name, points in variants.items():
        e = speclink.estimate_normals(points, k=12)
        np.testing.assert_array_equal(e.normal, expected.normal, err_msg=name)
    # Byte-swapped doubles are converted, not read as native ones.
    swapped = speclink.estimate_normals(base.astype(">f8"), k=12)
    np.testing.assert_array_equal(swapped.normal, expected.normal)
    as32 = base.astype(np.float32)
    e32 = speclink.estimate_normals(as32, k=12)
    e64 = speclink.estimate_normals(as32.astype(np.float64), k=12)
    np.testing.assert_array_equal(e32.normal, e64.normal)
    grid = rng.integers(0, 100, size=(2000, 3))
    assert speclink.estimate_normals(grid, k=12).normal.shape == (2000, 3)


def test_threads_do_not_change_the_result():
    p = fibonacci_sphere(4000)
    one = speclink.estimate_normals(p, threads=1)
    two = speclink.estimate_normals(p, threads=2)
    np.testing.assert_array_equal(one.normal, two.normal)
    np.testing.assert_array_equal(one.k_used, two.k_used)


@pytest.mark.parametrize(
    "points, error, message",
    [
        (np.zeros((0, 3)), ValueError, r"points: no points \(shape \(0, 3\)\)"),
        (np.zeros((10, 2)), ValueError, r"points: expected shape \(N, 3\), got \(10, 2\)"),
        (np.zeros(9), ValueError, r"expected shape \(N, 3\), got \(9,\)"),
        (np.zeros((10, 3), dtype=bool), TypeError, "expected real numbers.*got dtype bool"),
        (np.zeros((10, 3), dtype=complex), TypeError, "got dtype complex128"),
        (np.array([["a", "b", "c"]]), TypeError, "got dtype <U1"),
        (np.array([[object(), 1, 2]], dtype=object), TypeError, "got dtype object"),
        ("points.ply", TypeError, "got dtype <U10"),
        (None, TypeError, "got dtype object"),
    ],
)
def test_bad_arrays_raise_clear_errors(points, error, message):
    with pytest.raises(error, match=message):
        speclink.estimate_normals(points)


def test_non_finite_points_are_named_by_row():
    p = fibonacci_sphere(100)
    p[42, 1] = np.inf
    with pytest.raises(ValueError, match=r"points: row 42 is \(.*, inf, .*\): coordinates must"):
        speclink.estimate_normals(p)
    with pytest.raises(ValueError, match="row 7"):
        speclink.KdTree(np.where(np.arange(100)[:, None] == 7, np.nan, p))


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(k=2), ValueError, "k: 2, expected 3 .. 65535"),
        (dict(k=70000), ValueError, "k: 70000"),
        (dict(k="big"), ValueError, "k: 'big', expected 'auto'"),
        (dict(k=12.0), TypeError, "k: expected a whole number"),
        (dict(k=True), TypeError, "k: expected a whole number"),
        (dict(method="svd"), ValueError, "method: 'svd', expected 'jet' or 'pca'"),
        (dict(orient="up"), ValueError, "orient: 'up', expected"),
        (dict(orient="viewpoint"), ValueError, r"give the viewpoint itself"),
        (dict(orient=(0, np.nan, 0)), ValueError, "orient: .*must be finite"),
        (dict(orient=(0, 0)), ValueError, r"orient: expected 3 numbers"),
        (dict(orient="sensor"), ValueError, "the points have no sensor pose"),
        (dict(radius=-1.0), ValueError, "radius: -1.0, expected a distance >= 0"),
        (dict(radius=np.nan), ValueError, "radius: nan"),
        (dict(threads=-1), ValueError, "threads: -1"),
    ],
)
def test_bad_options_raise_clear_errors(kwargs, error, message):
    with pytest.raises(error, match=message):
        speclink.estimate_normals(fibonacci_sphere(200), **kwargs)


def test_viewpoint_orients_towards_it():
    p = fibonacci_sphere(2000)
    p = p[p[:, 2] > 0.2]  # a cap, seen from above
    e = speclink.estimate_normals(p, k=12, orient=(0.0, 0.0, 5.0))
    to_view = np.array([0.0, 0.0, 5.0]) - p
    assert (np.einsum("ij,ij->i", e.normal, to_view) > 0).all()
    assert e.orient == "viewpoint"
