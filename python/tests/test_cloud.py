"""speclink.read_cloud and speclink.Cloud: arrays, views, sensors, grids and read errors."""

import gc
import json

import numpy as np
import pytest

import speclink
from conftest import run_cli


def test_ply_scan_positions_are_a_read_only_view(data_dir):
    cloud = speclink.read_cloud(data_dir / "stanford-bunny/scans/bun000.ply")
    p = cloud.positions
    assert p.dtype == np.float64 and p.ndim == 2 and p.shape[1] == 3
    assert len(cloud) == p.shape[0] > 40000
    assert np.isfinite(p).all()
    # Two reads are views of one buffer (no copy), and neither may be written.
    assert np.shares_memory(p, cloud.positions)
    assert not p.flags.writeable
    with pytest.raises(ValueError):
        p[0, 0] = 1.0
    assert cloud.source["format"] == "ply"
    lo, hi = cloud.bounds()
    np.testing.assert_array_equal(lo, p.min(axis=0))
    np.testing.assert_array_equal(hi, p.max(axis=0))


def test_view_keeps_the_cloud_alive(data_dir):
    cloud = speclink.read_cloud(data_dir / "stanford-bunny/scans/bun000.ply")
    p = cloud.positions
    copy = np.array(p)
    del cloud
    gc.collect()
    np.testing.assert_array_equal(p, copy)


def test_merged_scans_carry_their_sensors(data_dir):
    cloud = speclink.read_cloud(data_dir / "stanford-bunny/scans/bun.conf")
    assert len(cloud.scans) == len(cloud.sensors) == len(cloud.source["scans_merged"]) > 1
    assert sum(s.point_count for s in cloud.scans) == len(cloud)
    for sensor in cloud.sensors:
        assert sensor.kind == "direction"
        assert sensor.direction.shape == (3,)
        assert abs(np.linalg.norm(sensor.direction) - 1.0) < 1e-9
        assert abs(np.linalg.norm(sensor.orientation) - 1.0) < 1e-9
    which = cloud.scan_of_point
    assert which.dtype == np.uint16 and which.shape == (len(cloud),)
    np.testing.assert_array_equal(np.bincount(which), [s.point_count for s in cloud.scans])


def test_organized_pcd_has_a_grid_of_point_indices(data_dir):
    cloud = speclink.read_cloud(data_dir / "pcl/table_scene_mug_stereo_textured.pcd")
    grid = cloud.grid
    assert grid.dtype == np.int32 and grid.shape == (480, 640)
    seen = grid[grid >= 0]
    # Every point sits in exactly one cell; the cells of non-finite pixels are empty (-1).
    np.testing.assert_array_equal(np.sort(seen), np.arange(len(cloud)))
    assert (grid < 0).sum() == cloud.nonfinite_dropped > 0
    assert sorted(cloud.channels) == ["alpha", "blue", "green", "red"]
    assert cloud.channels["red"].shape == (len(cloud),)
    assert cloud.channel_types["red"] == "uchar"
    assert cloud.channels["red"].max() <= 255


def test_cloud_from_arrays():
    rng = np.random.default_rng(1)
    p = rng.normal(size=(100, 3))
    n = p / np.linalg.norm(p, axis=1, keepdims=True)
    cloud = speclink.Cloud(p, normals=n)
    np.testing.assert_array_equal(cloud.positions, p)
    np.testing.assert_allclose(cloud.normals, n.astype(np.float32))
    assert cloud.grid is None and cloud.scan_of_point is None and cloud.scans == []
    with pytest.raises(ValueError, match="normals: 99 rows for 100 positions"):
        speclink.Cloud(p, normals=n[:99])
    with pytest.raises(ValueError, match=r"positions: row 3 is \(nan, "):
        q = p.copy()
        q[3, 0] = np.nan
        speclink.Cloud(q)


def test_missing_file_is_a_file_error_with_the_clis_message(scratch):
    missing = scratch / "missing.ply"
    with pytest.raises(speclink.FileError) as info:
        speclink.read_cloud(missing)
    e = info.value
    assert isinstance(e, speclink.Error) and isinstance(e, RuntimeError)
    assert e.file == str(missing)
    cli = run_cli("info", missing, check=False)
    assert cli.returncode == 1
    assert cli.stderr.strip() == f"speclink info: {e}"


def test_every_broken_cloud_fails_with_the_clis_message(data_dir):
    """Each broken file of the C++ tests' corpus raises speclink.Error (never crashes), with the
    message `speclink info` gives for it."""
    bad = data_dir.parent / "tests" / "data" / "bad"
    files = sorted(
        f for f in bad.iterdir() if f.suffix not in (".obj", ".json") and "scene" not in f.name
    )
    assert len(files) > 80
    cli = json.loads(run_cli("info", "--json", *files, check=False).stdout)
    by_file = {entry["file"]: entry for entry in cli}
    failed = 0
    for f in files:
        expected = by_file[str(f)]
        try:
            speclink.read_cloud(f)
        except speclink.Error as e:
            failed += 1
            assert "error" in expected, f"{f.name}: the CLI read it, Python raised {e}"
            assert str(e) == expected["error"], f.name
            if isinstance(e, speclink.FileError):
                assert e.where == expected["where"] and e.message == expected["message"]
        else:
            assert "error" not in expected, f"{f.name}: the CLI failed, Python read it"
    assert failed > 80


def test_reject_nonfinite_and_columns(scratch):
    xyz = scratch / "points.xyz"
    xyz.write_text("0 0 0 1\n1 0 0 2\nnan 1 0 3\n0 1 0 4\n")
    cloud = speclink.read_cloud(xyz, columns=["x", "y", "z", "intensity"])
    assert len(cloud) == 3 and cloud.nonfinite_dropped == 1
    np.testing.assert_array_equal(cloud.channels["intensity"], [1, 2, 4])
    with pytest.raises(speclink.FileError, match="points.xyz: line 3"):
        speclink.read_cloud(xyz, reject_nonfinite=True)

    with pytest.raises(TypeError, match=r"columns: expected a list of column names, got the "
                                        r"string 'xyz'"):
        speclink.read_cloud(xyz, columns="xyz")
    with pytest.raises(TypeError, match="reject_nonfinite: expected True or False, got 'yes'"):
        speclink.read_cloud(xyz, reject_nonfinite="yes")
