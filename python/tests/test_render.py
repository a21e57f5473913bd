"""speclink.render: the CLI's image bit for bit, determinism, progress, interruption, errors."""

import json

import numpy as np
import pytest

import speclink
from conftest import DATA_DIR, run_cli

W, H, SAMPLES = 40, 30, 2


@pytest.fixture(scope="module")
def caustic_scene():
    return speclink.load_scene(DATA_DIR / "scenes/glass-ball-caustic.json")


def test_render_is_the_clis_image(data_dir, scratch, caustic_scene):
    exr = scratch / "cli.exr"
    run_cli("render", "--scene", data_dir / "scenes/glass-ball-caustic.json", "--samples", SAMPLES,
            "--width", W, "--height", H, "--out", exr, "--quiet")
    image = speclink.render(caustic_scene, samples=SAMPLES, width=W, height=H)
    assert image.dtype == np.float32 and image.shape == (H, W, 3)
    assert image.flags.c_contiguous and not image.flags.owndata  # the library's pixels
    np.testing.assert_array_equal(image, speclink.read_exr(exr))
    assert np.isfinite(image).all() and (image >= 0).all() and image.max() > 0


def test_render_is_deterministic_for_a_seed(caustic_scene):
    a = speclink.render(caustic_scene, samples=1, width=24, height=18, seed=5, threads=1)
    b = speclink.render(caustic_scene, samples=1, width=24, height=18, seed=5, threads=2)
    c = speclink.render(caustic_scene, samples=1, width=24, height=18, seed=6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_caustics_none_darkens_the_caustic(caustic_scene):
    kwargs = dict(samples=2, width=W, height=H, light_paths=0)
    with_caustic = speclink.render(caustic_scene, caustics="connect", **kwargs)
    without = speclink.render(caustic_scene, caustics="none", **kwargs)
    assert (with_caustic >= without - 1e-6).all()
    assert with_caustic.sum() > without.sum()


def test_one_side_keeps_the_scenes_aspect_ratio(caustic_scene):
    # glass-ball-caustic.json's camera is 4:3, as the CLI's --width alone keeps it.
    image = speclink.render(caustic_scene, samples=1, width=16, light_paths=0, caustics="none")
    assert image.shape == (12, 16, 3)
    with pytest.raises(ValueError, match="more than 16384; give both"):
        speclink.render(caustic_scene, samples=1, height=16000)


def test_progress_counts_every_row(caustic_scene):
    calls = []
    speclink.render(caustic_scene, samples=1, width=16, height=12, light_paths=0,
                    progress=lambda phase, done, total: calls.append((phase, done, total)))
    rows = [c for c in calls if c[0] == "rows"]
    assert len(rows) == 12 and all(total == 12 for _, _, total in rows)
    assert sorted(done for _, done, _ in rows) == list(range(1, 13))


def test_an_exception_in_progress_stops_the_render(caustic_scene):
    calls = []

    def stop(phase, done, total):
        if phase == "rows":
            calls.append(done)
        if phase == "rows" and done == 3:
            raise KeyboardInterrupt("stop here")

    with pytest.raises(KeyboardInterrupt, match="stop here"):
        speclink.render(caustic_scene, samples=1, width=16, height=64, light_paths=0,
                        progress=stop, threads=1)
    assert calls == [1, 2, 3]  # one thread: no row ran after the row that raised


def test_exr_round_trip(scratch):
    rng = np.random.default_rng(2)
    image = rng.uniform(0, 4, size=(5, 7, 3)).astype(np.float32)
    speclink.write_exr(scratch / "x.exr", image)
    np.testing.assert_array_equal(speclink.read_exr(scratch / "x.exr"), image)
    # An existing file is kept unless asked; asked, it is replaced whole.
    with pytest.raises(FileExistsError, match="overwrite=True"):
        speclink.write_exr(scratch / "x.exr", 2 * image)
    np.testing.assert_array_equal(speclink.read_exr(scratch / "x.exr"), image)
    speclink.write_exr(scratch / "x.exr", 2 * image, overwrite=True)
    np.testing.assert_array_equal(speclink.read_exr(scratch / "x.exr"), 2 * image)
    with pytest.raises(TypeError, match="overwrite: expected True or False"):
        speclink.write_exr(scratch / "z.exr", image, overwrite=1)
    with pytest.raises(speclink.FileError, match="no-such-dir"):
        speclink.write_exr(scratch / "no-such-dir" / "w.exr", image)
    (scratch / "d.exr").mkdir()
    with pytest.raises(IsADirectoryError, match="is a directory"):
        speclink.write_exr(scratch / "d.exr", image, overwrite=True)
    with pytest.raises(ValueError, match=r"image: expected shape \(H, W, 3\)"):
        speclink.write_exr(scratch / "y.exr", image[..., :2])
    with pytest.raises(speclink.FileError, match="missing.exr"):
        speclink.read_exr(scratch / "missing.exr")
    bad = image.copy()
    bad[3, 1, 2] = np.nan
    with pytest.raises(ValueError, match=r"image: pixel \(row 3, column 1\) is not finite"):
        speclink.write_exr(scratch / "nan.exr", bad)
    huge = image.astype(np.float64)
    huge[0, 6, 0] = 1e300  # inf in float32
    with pytest.raises(ValueError, match=r"image: pixel \(row 0, column 6\) is not finite"):
        speclink.write_exr(scratch / "huge.exr", huge)
    assert not (scratch / "nan.exr").exists() and not (scratch / "huge.exr").exists()


def test_render_errors(caustic_scene):
    no_camera = speclink.load_scene({
        "materials": {"white": {"type": "diffuse"}},
        "objects": [{"type": "sphere", "material": "white", "center": [0, 0, 0], "radius": 1}],
    })
    with pytest.raises(speclink.Error, match=r"^<scene dict>: no camera to render from"):
        speclink.render(no_camera)
    for kwargs, error, message in [
        (dict(samples=0), ValueError, "samples: 0, expected 1 .. 1000000"),
        (dict(width=0), ValueError, "width: 0, expected 1 .. 16384"),
        (dict(width=8192, height=8193), ValueError, "more than speclink renders"),
        (dict(caustics="photons"), ValueError, "caustics: 'photons', expected 'mis'"),
        (dict(light_paths=-1), ValueError, "light_paths: -1"),
        (dict(light_paths="many"), ValueError, "light_paths: 'many'"),
        (dict(progress=3), TypeError, "progress: expected a callable"),
        (dict(seed=-1), ValueError, "seed: -1"),
    ]:
        with pytest.raises(error, match=message):
            speclink.render(caustic_scene, **kwargs)
    with pytest.raises(TypeError, match=r"scene: expected a Scene \(speclink.load_scene\(path\)\)"):
        speclink.render({"camera": {}})


def test_an_environment_renders_as_the_cli_renders_it(scratch):
    """A mirror ball on a floor under a gradient sky and no light: the sky lights the floor and
    shows in the ball, as in `speclink render`."""
    scene = {
        "materials": {"chrome": {"type": "mirror"}, "white": {"type": "diffuse", "albedo": 0.8}},
        "objects": [
            {"name": "ball", "type": "sphere", "material": "chrome", "center": [0, 0, 1],
             "radius": 1},
            {"name": "floor", "type": "quad", "material": "white", "corner": [-4, -4, 0],
             "e1": [8, 0, 0], "e2": [0, 8, 0]},
        ],
        "environment": {"type": "gradient", "zenith": [0.2, 0.3, 0.8], "horizon": 0.9,
                        "ground": 0.1},
        "camera": {"eye": [0, -5, 2], "look_at": [0, 0, 0.8], "up": [0, 0, 1], "fov": 40,
                   "width": 24, "height": 18},
    }
    path = scratch / "sky.json"
    path.write_text(json.dumps(scene))
    exr = scratch / "cli.exr"
    run_cli("render", "--scene", path, "--samples", 2, "--environment-paths", 2, "--out", exr,
            "--quiet")
    image = speclink.render(speclink.load_scene(path), samples=2, environment_paths=2)
    np.testing.assert_array_equal(image, speclink.read_exr(exr))
    assert image.min() > 0  # every pixel sees the sky, directly or through the ball or floor
    no_sky = {k: v for k, v in scene.items() if k != "environment"}
    dark = speclink.render(speclink.load_scene(no_sky), samples=1)
    assert dark.max() == 0  # no light and no sky: black
    with pytest.raises(ValueError, match="environment_paths: 0"):
        speclink.render(speclink.load_scene(path), environment_paths=0)


def test_light_image_samples_are_the_clis(data_dir, scratch):
    # A sphere light seen in a mirror ball: the light images, or the camera paths alone (0).
    scene = {
        "materials": {"chrome": {"type": "mirror", "albedo": 0.8}},
        "objects": [{"name": "ball", "type": "sphere", "material": "chrome", "center": [0, 0, 0],
                     "radius": 1}],
        "lights": [{"type": "sphere", "center": [1.6, -3, 1.4], "radius": 0.05,
                    "radiance": 400}],
        "camera": {"eye": [0, -5, 0], "look_at": [0, 0, 0], "up": [0, 0, 1], "fov": 30,
                   "width": 24, "height": 18},
    }
    path = scratch / "mirror.json"
    path.write_text(json.dumps(scene))
    for m in (0, 64):
        exr = scratch / f"cli{m}.exr"
        run_cli("render", "--scene", path, "--samples", 2, "--light-image-samples", m, "--out",
                exr, "--quiet")
        image = speclink.render(speclink.load_scene(path), samples=2, light_image_samples=m)
        np.testing.assert_array_equal(image, speclink.read_exr(exr))
    with pytest.raises(ValueError, match="light_image_samples: -1"):
        speclink.render(speclink.load_scene(path), light_image_samples=-1)
