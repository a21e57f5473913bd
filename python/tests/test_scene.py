"""speclink.load_scene and speclink.connect: scenes from files and dicts, connections against the
CLI and the law of reflection, and the errors of both."""

import json

import numpy as np
import pytest

import speclink
from conftest import run_cli

MIRROR_BALL = {
    "materials": {"chrome": {"type": "mirror", "albedo": 1}},
    "objects": [
        {"name": "ball", "type": "sphere", "material": "chrome", "center": [0, 0, 0], "radius": 1}
    ],
    "lights": [{"name": "key", "type": "point", "position": [0, 3, 1], "intensity": 1}],
}


def test_scene_from_a_file(data_dir):
    scene = speclink.load_scene(data_dir / "scenes/glass-ball-caustic.json")
    assert [o["name"] for o in scene.objects] == ["ball", "floor"]
    assert [m["type"] for m in scene.materials] == ["dielectric", "diffuse"]
    assert scene.lights[0]["type"] == "point"
    np.testing.assert_array_equal(scene.lights[0]["position"], [0.3, 0.2, 5])
    assert scene.camera["width"] == 640 and scene.camera["fov"] == 45
    assert scene.scale > 0 and len(scene.log) >= 2


def test_scene_from_a_dict_with_relative_files(data_dir):
    scene = speclink.load_scene(
        {
            "materials": {"chrome": {"type": "mirror"}},
            "objects": [{"name": "mesh", "type": "mesh", "material": "chrome", "file": "sphere.obj"}],
        },
        base_dir=data_dir / "scenes",
    )
    assert scene.objects[0]["backend"] == "mesh" and scene.objects[0]["primitives"] > 100
    assert scene.camera is None


def test_scene_errors_carry_the_clis_message(scratch):
    bad = dict(MIRROR_BALL, objects=[dict(MIRROR_BALL["objects"][0], radius=-1)])
    path = scratch / "bad.json"
    path.write_text(json.dumps(bad))
    with pytest.raises(speclink.FileError) as info:
        speclink.load_scene(path)
    e = info.value
    assert e.where == "/objects/0/radius"
    assert e.message == "expected a positive number, got -1"
    cli = run_cli("connect", "--scene", path, "--from", "0,0,2", check=False)
    assert cli.returncode == 1 and cli.stderr.strip() == f"speclink connect: {e}"
    with pytest.raises(speclink.FileError, match=r"^<scene dict>: /objects/0/radius: expected a"):
        speclink.load_scene(bad)
    with pytest.raises(ValueError, match="the dict is not JSON"):
        speclink.load_scene({"objects": [float("nan")]})
    with pytest.raises(speclink.FileError, match="missing.json"):
        speclink.load_scene(scratch / "missing.json")


def test_mirror_reflection_obeys_the_law_of_reflection():
    scene = speclink.load_scene(MIRROR_BALL)
    x0 = np.array([3.0, 0.5, 0.0])
    paths = speclink.connect(scene, x0, bounces=1)
    assert len(paths) == 1
    p = paths[0]
    assert p.signature == "ball:reflect" and p.events == ["reflect"]
    v, n = p.vertices[0], p.normals[0]
    assert abs(np.linalg.norm(v) - 1.0) < 1e-9
    np.testing.assert_allclose(n, v, atol=1e-9)  # a unit sphere's outward normal
    target = np.array([0.0, 3.0, 1.0])
    bisector = (x0 - v) / np.linalg.norm(x0 - v) + (target - v) / np.linalg.norm(target - v)
    np.testing.assert_allclose(bisector / np.linalg.norm(bisector), n, atol=1e-7)
    assert p.residual < 1e-6 and p.geometry_term > 0
    assert p.polyline.shape == (3, 3)


def test_connections_match_the_cli(data_dir, scratch):
    scene_path = data_dir / "scenes/glass-sphere.json"
    out = scratch / "connect.json"
    run_cli("connect", "--scene", scene_path, "--from", "0.2,0.1,0", "--json", out, "--quiet")
    cli = json.loads(out.read_text())
    paths = speclink.connect(speclink.load_scene(scene_path), (0.2, 0.1, 0.0))
    assert len(paths) == len(cli["solutions"]) > 0
    for ours, theirs in zip(paths, cli["solutions"]):
        assert ours.signature == theirs["signature"]
        np.testing.assert_array_equal(ours.vertices, [v["position"] for v in theirs["vertices"]])
        np.testing.assert_array_equal(ours.normals, [v["normal"] for v in theirs["vertices"]])
        assert ours.residual == theirs["residual"]
        assert ours.jacobian_det == theirs["jacobian_det"]
        assert ours.geometry_term == pytest.approx(1.0 / abs(theirs["jacobian_det"]))
    assert paths[0].events == ["refract-in", "refract-out"]


def test_connect_targets_lights_and_casters():
    two_lights = dict(MIRROR_BALL, lights=MIRROR_BALL["lights"] * 2)
    scene = speclink.load_scene(two_lights)
    with pytest.raises(ValueError, match=r"target=\(x, y, z\) is required: the scene has 2 lights"):
        speclink.connect(scene, (3, 0.5, 0))
    assert len(speclink.connect(scene, (3, 0.5, 0), light=1, bounces=1)) == 1
    with pytest.raises(ValueError, match=r"light 2: the scene has 2 lights \(0 .. 1\)"):
        speclink.connect(scene, (3, 0.5, 0), light=2)
    with pytest.raises(ValueError, match="give target or light, not both"):
        speclink.connect(scene, (3, 0.5, 0), (0, 3, 1), light=0)
    with pytest.raises(ValueError, match="casters: the scene has no object named 'floor'"):
        speclink.connect(scene, (3, 0.5, 0), light=0, casters=["floor"])
    no_light = speclink.load_scene(dict(MIRROR_BALL, lights=[]))
    with pytest.raises(ValueError, match="the scene has no light"):
        speclink.connect(no_light, (3, 0.5, 0))
    assert len(speclink.connect(no_light, (3, 0.5, 0), (0, 3, 1), bounces=1)) == 1


def test_connect_bad_arguments():
    scene = speclink.load_scene(MIRROR_BALL)
    for kwargs, error, message in [
        (dict(bounces=0), ValueError, "bounces: 0, expected 1 .. 64"),
        (dict(tolerance=0.5), ValueError, "tolerance: 0.5, expected 0 < tolerance <= 0.1"),
        (dict(solver="newton"), ValueError, "solver: 'newton', expected 'lm' or 'gd'"),
        (dict(loss="max"), ValueError, "loss: 'max'"),
        (dict(seeds=0), ValueError, "seeds: 0"),
    ]:
        with pytest.raises(error, match=message):
            speclink.connect(scene, (3, 0.5, 0), **kwargs)
    with pytest.raises(TypeError, match=r"casters: expected a list of object names, got the "
                                        r"string 'chrome' \(write \['chrome'\]\)"):
        speclink.connect(scene, (3, 0.5, 0), casters="chrome")
    with pytest.raises(TypeError, match=r"casters: expected object names \(strings\), got 3"):
        speclink.connect(scene, (3, 0.5, 0), casters=[3])
    with pytest.raises(TypeError, match="tir: expected True or False, got 'no'"):
        speclink.connect(scene, (3, 0.5, 0), tir="no")
    with pytest.raises(TypeError, match="fresnel: expected True or False, got 0"):
        speclink.connect(scene, (3, 0.5, 0), fresnel=0)
    with pytest.raises(TypeError, match=r"scene: expected a Scene \(speclink.load_scene\(path\)\), "
                                        r"got 'mirror.json'"):
        speclink.connect("mirror.json", (3, 0.5, 0))
    with pytest.raises(ValueError, match=r"x0: \(nan, 0, 0\): coordinates must be finite"):
        speclink.connect(scene, (np.nan, 0, 0))
    with pytest.raises(ValueError, match=r"x0: beyond \+-1e15"):
        speclink.connect(scene, (1e20, 0, 0))
    with pytest.raises(ValueError, match=r"target: beyond \+-1e15"):
        speclink.connect(scene, (3, 0.5, 0), target=(0, 0, -1e16))
    with pytest.raises(ValueError, match=r"x0: expected 3 numbers \(x, y, z\), got shape \(2,\)"):
        speclink.connect(scene, (0, 0))
    diffuse = speclink.load_scene(
        dict(MIRROR_BALL, materials={"chrome": {"type": "diffuse"}})
    )
    with pytest.raises(speclink.Error, match="no specular object"):
        speclink.connect(diffuse, (3, 0.5, 0))
