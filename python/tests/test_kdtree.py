"""speclink.KdTree: exact k nearest neighbours against brute force, shapes and bad input."""

import numpy as np
import pytest

import speclink


def brute_force(points, queries, k):
    d = np.linalg.norm(queries[:, None, :] - points[None, :, :], axis=2)
    order = np.argsort(d, axis=1, kind="stable")[:, :k]
    return order, np.take_along_axis(d, order, axis=1)


def test_knn_matches_brute_force():
    rng = np.random.default_rng(7)
    points = rng.uniform(-1, 1, size=(3000, 3))
    queries = rng.uniform(-1.2, 1.2, size=(200, 3))
    tree = speclink.KdTree(points)
    assert len(tree) == 3000
    idx, dist = tree.knn(queries, 10)
    assert idx.shape == dist.shape == (200, 10)
    assert idx.dtype == np.uint32 and dist.dtype == np.float32
    want_idx, want_dist = brute_force(points, queries, 10)
    np.testing.assert_array_equal(idx, want_idx)
    np.testing.assert_allclose(dist, want_dist, rtol=1e-5, atol=1e-6)
    # Sorted, and the results are the library's vectors handed over (no copy).
    assert (np.diff(dist, axis=1) >= 0).all()
    assert not idx.flags.owndata and idx.base is not None


def test_far_from_the_origin_keeps_precision():
    rng = np.random.default_rng(8)
    local = rng.uniform(-1, 1, size=(2000, 3))
    offset = np.array([5.0e6, -3.0e6, 1.0e3])  # UTM-like coordinates
    tree = speclink.KdTree(local + offset)
    idx, dist = tree.knn(local[:50] + offset, 5)
    want_idx, want_dist = brute_force(local, local[:50], 5)
    np.testing.assert_array_equal(idx, want_idx)
    np.testing.assert_allclose(dist, want_dist, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(tree.centre, offset, atol=2.0)


def test_single_query_and_k_beyond_the_points():
    points = np.array([[0.0, 0, 0], [1, 0, 0], [0, 2, 0]])
    tree = speclink.KdTree(points)
    idx, dist = tree.knn((0.9, 0.0, 0.0), 2)
    assert idx.shape == (2,)
    np.testing.assert_array_equal(idx, [1, 0])
    np.testing.assert_allclose(dist, [0.1, 0.9], rtol=1e-6)
    idx, dist = tree.knn(np.zeros((4, 3)), 10)  # only 3 points: 3 columns
    assert idx.shape == (4, 3)
    np.testing.assert_array_equal(idx[0], [0, 1, 2])
    idx, dist = tree.knn(np.zeros((0, 3)), 2)
    assert idx.shape == (0, 2)


def test_byte_swapped_and_integer_points_are_converted():
    points = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    for variant in (points.astype(">f8"), points.astype(">i4"), points.astype(np.float32)):
        np.testing.assert_array_equal(speclink.KdTree(variant).centre, [2.5, 3.5, 4.5])
    idx, _ = speclink.KdTree(points).knn(points.astype(">f8"), 1)
    np.testing.assert_array_equal(idx[:, 0], [0, 1])


def test_duplicates_are_all_returned():
    points = np.repeat([[1.0, 2.0, 3.0]], 5, axis=0)
    idx, dist = speclink.KdTree(points).knn([1.0, 2.0, 3.0], 5)
    np.testing.assert_array_equal(np.sort(idx), np.arange(5))
    np.testing.assert_array_equal(dist, 0.0)


@pytest.mark.parametrize(
    "queries, k, error, message",
    [
        (np.zeros((2, 3)), 0, ValueError, "k: 0, expected 1 .. 2147483647"),
        (np.zeros((2, 3)), 2.5, TypeError, "k: expected a whole number, got 2.5"),
        (np.zeros((2, 3)), True, TypeError, "k: expected a whole number, got True"),
        (np.zeros((2, 3)), 2**40, ValueError, "k: 1099511627776, expected 1 .. 2147483647"),
        (np.array([[0.0, 0, 0], [1e300, 0, 0]]), 2, ValueError,
         r"queries row 1: too far from the tree's points for its float distances"),
        (np.array([[0.0, np.nan, 0.0]]), 3, ValueError, r"queries: row 0 is \(0, nan, 0\)"),
        (np.zeros((2, 4)), 3, ValueError, r"expected shape \(N, 3\) or \(3,\), got \(2, 4\)"),
        (np.zeros((2, 3), dtype=complex), 3, TypeError, "got dtype complex128"),
    ],
)
def test_bad_queries(queries, k, error, message):
    tree = speclink.KdTree(np.eye(3))
    with pytest.raises(error, match=message):
        tree.knn(queries, k)


def test_bad_trees():
    with pytest.raises(ValueError, match=r"points: no points"):
        speclink.KdTree(np.zeros((0, 3)))
    with pytest.raises(ValueError, match=r"leaf_size: 0, expected 1 \.\. 1048576"):
        speclink.KdTree(np.eye(3), leaf_size=0)
    with pytest.raises(TypeError, match="leaf_size: expected a whole number, got '8'"):
        speclink.KdTree(np.eye(3), leaf_size="8")
    with pytest.raises(ValueError, match="float"):
        speclink.KdTree(np.array([[0.0, 0, 0], [1e300, 0, 0]]))


def test_a_cloud_makes_the_tree_of_its_positions(data_dir):
    cloud = speclink.read_cloud(data_dir / "stanford-bunny" / "scans" / "bun000.ply")
    queries = cloud.positions[::50]
    idx, dist = speclink.KdTree(cloud).knn(queries, 4)
    want_idx, want_dist = speclink.KdTree(cloud.positions).knn(queries, 4)
    np.testing.assert_array_equal(idx, want_idx)
    np.testing.assert_array_equal(dist, want_dist)
