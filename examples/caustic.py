#!/usr/bin/python3
"""A caustic rendered with speclink and shown with matplotlib, beside the same view without it.

    PYTHONPATH=build/python /usr/bin/python3 examples/caustic.py [--scene S.json] [--out PNG]

The default scene (data/scenes/glass-ball-caustic.json) is a glass ball above a floor under a
point light: the light it focuses into its shadow is a caustic that path tracing cannot render
(a point light is never hit), drawn here by specular connections. Without --out the figure is
shown in a window; with it, it is saved there.
"""

import argparse
import pathlib
import sys
import time

import numpy as np

import speclink

ROOT = pathlib.Path(__file__).resolve().parents[1]


def srgb(linear, exposure):
    """Linear radiance to displayable sRGB in [0, 1]."""
    x = np.clip(linear * exposure, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def progress(phase, done, total):
    if phase == "rows" and (done == total or done % max(1, total // 20) == 0):
        print(f"\r  rendering rows {done}/{total}", end="" if done < total else "\n", flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scene", default=ROOT / "data/scenes/glass-ball-caustic.json")
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    parser.add_argument("--exposure", type=float, default=1.0)
    parser.add_argument("--out", help="save the figure to this file instead of showing it")
    args = parser.parse_args()

    import matplotlib

    if args.out:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scene = speclink.load_scene(args.scene)
    print("\n".join(scene.log))
    images = {}
    for caustics in ("mis", "none"):
        print(f"caustics={caustics!r}:")
        t0 = time.perf_counter()
        images[caustics] = speclink.render(scene, samples=args.samples, width=args.width,
                                           height=args.height, caustics=caustics,
                                           progress=progress)
        print(f"  {time.perf_counter() - t0:.2f} s, mean radiance {images[caustics].mean():.4g}")

    caustic = images["mis"] - images["none"]
    print(f"the caustic adds {caustic.sum() / max(images['none'].sum(), 1e-30) * 100:.1f} % "
          f"to the image's light, brightest {caustic.max():.3g}")
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, (name, title) in zip(axes, [("mis", "with caustics"), ("none", "caustics='none'")]):
        ax.imshow(srgb(images[name], args.exposure))
        ax.set_title(title)
        ax.axis("off")
    fig.suptitle(pathlib.Path(args.scene).name)
    fig.tight_layout()
    if args.out:
        fig.savefig(args.out, dpi=100)
        print(f"wrote {args.out}")
    else:
        plt.show()
    return 0


if __name__ == "__main__":
    sys.exit(main())
