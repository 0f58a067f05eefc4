#!/usr/bin/env python3
"""Write the sample assets the batch Makefile bakes: assets/NAME/high.* and, where the asset has
one, assets/NAME/low.obj. Usage: python make_assets.py [FOLDER] (default: assets)."""

from __future__ import annotations

import os
import shutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def main(folder: str) -> None:
    from bakery.mesh import save_obj, save_ply
    from bakery.scenes import heightfield_high, unit_quad
    from bakery.scenes.demo import write_demo_scene

    os.makedirs(folder, exist_ok=True)
    # a noise-displaced sphere over a UV sphere (the demo scene)
    write_demo_scene(os.path.join(folder, "sphere"), overwrite=True)
    # an analytic height field over a quad
    os.makedirs(os.path.join(folder, "plane"), exist_ok=True)
    save_ply(os.path.join(folder, "plane", "high.ply"), heightfield_high(256))
    save_obj(os.path.join(folder, "plane", "low.obj"), unit_quad())
    # Keenan Crane's spot (public domain) with no low: bakery makes one
    os.makedirs(os.path.join(folder, "spot"), exist_ok=True)
    shutil.copy(os.path.join(HERE, "..", "tests", "data", "spot_triangulated.obj"), os.path.join(folder, "spot", "high.obj"))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "assets"))
