#!/usr/bin/env python3
"""The manual's light-map pictures: the Cornell box and Keenan Crane's spot on its floor, baked by
`bakery lightmap` (128^2, 1024 samples) and rendered with `bakery preview --lightmap`, side by side
with the light map itself (tone-mapped). Writes docs/figures/lightmap_cornell.png and
lightmap_spot.png.

Run by hand: python samples/figure_lightmap.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def main() -> None:
    from bench_lightmap import spot_scene

    from bakery.bake.mips import linear_to_srgb
    from bakery.io.imageio import read_image, write_image
    from bakery.scenes.rooms import cornell_box, write_scene

    out = os.path.join(HERE, "..", "docs", "figures")
    with tempfile.TemporaryDirectory() as tmp:
        for name, scene in (("cornell", cornell_box()), ("spot", spot_scene())):
            src = write_scene(scene, os.path.join(tmp, f"{name}.glb"))
            folder = os.path.join(tmp, name)
            subprocess.run([sys.executable, "-m", "cli", "lightmap", src, "-o", folder, "--res", "128", "--samples",
                            "1024", "-q"], check=True)
            view = os.path.join(tmp, f"{name}.png")
            subprocess.run([sys.executable, "-m", "cli", "preview", os.path.join(folder, "scene.glb"), "--lightmap",
                            os.path.join(folder, "lightmap.exr"), "-o", view, "--eye", "0.5,0.45,2.0", "--target",
                            "0.5,0.4,0.4", "--fov", "40", "--size", "384x384", "--supersample", "2", "-q"], check=True)
            img = read_image(view)[0][:, :, :3]
            E = read_image(os.path.join(folder, "lightmap.exr"))[0][:, :, :3]
            E = linear_to_srgb(np.clip(E / np.percentile(E[E > 0], 95), 0, 1))
            E = np.kron(E, np.ones((3, 3, 1)))
            write_image(os.path.join(out, f"lightmap_{name}.png"), np.concatenate([img, E], axis=1), bits=8,
                        linear=False)
            print("wrote", os.path.join(out, f"lightmap_{name}.png"))


if __name__ == "__main__":
    main()
