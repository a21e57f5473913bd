"""The scripts in examples/ run as a newcomer runs them, and say what they should."""

import re
import subprocess
import sys

from conftest import SOURCE_DIR


def run_example(name, *args):
    result = subprocess.run([sys.executable, str(SOURCE_DIR / "examples" / name), *map(str, args)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_caustic_example_saves_the_figure(scratch):
    out = scratch / "caustic.png"
    text = run_example("caustic.py", "--samples", 2, "--width", 64, "--height", 48, "--out", out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    added = float(re.search(r"the caustic adds ([0-9.]+) %", text).group(1))
    assert added > 0.1


def test_normals_example_compares_with_open3d():
    text = run_example("normals_vs_open3d.py")
    medians = dict(re.findall(r"^(\S+ k=\S+)\s.*median\s+([0-9.]+) deg", text, re.M))
    assert set(medians) == {"speclink k=auto", "speclink k=30", "Open3D k=30"}, text
    # All follow the surface (the scan's noise keeps each a few degrees off it), and at the same
    # k speclink's jet and Open3D's PCA agree to within a degree on this smooth scan.
    assert all(0 < float(m) < 10 for m in medians.values()), text
    assert abs(float(medians["speclink k=30"]) - float(medians["Open3D k=30"])) < 1, text
