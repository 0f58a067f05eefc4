#!/usr/bin/env python3
"""The whole texturing map set in one bake, against normal + AO alone, and the cost of writing
many maps: prints the manual's tables (docs/).

1. A 1.3M-triangle high (the demo's noise-displaced sphere, subdivided once more, in two named
   parts) over the demo's 48 x 24 UV sphere at 2048^2: `bakery bake` all-in (process start to
   files) and peak memory for normal + ao (64 rays) alone, and for normal, height, ao, bent_normal,
   curvature, position, id and thickness together; best of --repeat.
2. The 524,288-triangle plane of bench_bake.py, normal + height at 2048^2, all-in (against
   Blender 4.2's 6.4 s on this machine class, measured elsewhere).
3. PNG compression: a 2048^2 16-bit normal map written at zlib levels 0..9 (OpenImageIO,
   filter SUB): seconds and megabytes.

Run by hand: python samples/bench_mapset.py [--repeat 2]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
BLENDER_2048_S = 6.4  # Blender 4.2, the plane scene's normal + height at 2048^2 (bench_bake.py's figure)


def _bakery() -> list[str]:
    exe = shutil.which("bakery")
    return [exe] if exe else [sys.executable, "-m", "cli"]


def _run(cmd: list, repeat: int) -> tuple[float, float]:
    """Best all-in wall seconds of `repeat` runs of the command, and that run's peak MiB
    (bench_light.py's measure, this folder being on the path when a sample runs)."""
    from bench_light import _run as best_run

    return best_run(cmd, repeat)


def mapset(tmp: str, repeat: int) -> None:
    from bakery.mesh import Mesh, save_obj
    from bakery.scenes import displaced_sphere, uv_sphere

    high = displaced_sphere(subdivisions=8)
    up = high.vertices[high.faces].mean(axis=1)[:, 2] > 0
    high = Mesh(vertices=high.vertices, faces=high.faces, normals=high.normals, part=up.astype(np.int64),
                part_names=("bottom", "top"))
    hp, lp = os.path.join(tmp, "high.obj"), os.path.join(tmp, "low.obj")
    save_obj(hp, high)
    save_obj(lp, uv_sphere())
    base = _bakery() + ["bake", hp, "--low", lp, "--res", "2048", "--ao-rays", "64", "--front", "0.1", "--rear",
                        "0.1", "--match", "off", "--overwrite", "--quiet"]
    rows = []
    for maps in ("normal,ao", "normal,height,ao,bent_normal,curvature,position,id,thickness"):
        out = os.path.join(tmp, "out")
        wall, mib = _run(base + ["-o", out, "--maps", maps], repeat)
        with open(os.path.join(out, "report.json")) as fh:
            rep = json.load(fh)
        rows.append((maps, wall, mib, rep["timings"], rep["counts"]["ao_rays"]))
    print(f"## The map set: {high.n_faces:,}-triangle high onto the 48 x 24 UV sphere, 2048^2, best of {repeat}\n")
    print("| maps | all-in s | vs normal + ao | peak MiB | AO + thickness rays | occlusion s | write s |")
    print("|---|---|---|---|---|---|---|")
    for maps, wall, mib, t, rays in rows:
        print(f"| {maps} | {wall:.2f} | {wall / rows[0][1]:.2f}x | {mib:.0f} | {rays / 1e6:.0f}M | "
              f"{t.get('occlusion', 0):.2f} | {t.get('write', 0):.2f} |")
    print()


def plane(tmp: str, repeat: int) -> None:
    from bakery.scenes import write_plane_scene

    folder = os.path.join(tmp, "plane")
    os.makedirs(folder, exist_ok=True)
    hp, lp = write_plane_scene(folder, 512)
    wall, mib = _run(_bakery() + ["bake", hp, "--low", lp, "-o", os.path.join(folder, "out"), "--res", "2048",
                                  "--overwrite", "--quiet"], repeat)
    with open(os.path.join(folder, "out", "report.json")) as fh:
        t = json.load(fh)["timings"]
    print(f"## The plane, normal + height at 2048^2, best of {repeat}\n")
    print("| all-in s | Blender s | target (a quarter) s | peak MiB | " + " | ".join(f"{k} s" for k in t) + " |")
    print("|---|---|---|---|" + "---|" * len(t))
    print(f"| {wall:.2f} | {BLENDER_2048_S} | {BLENDER_2048_S / 4:.2f} | {mib:.0f} | "
          + " | ".join(f"{v:.3f}" for v in t.values()) + " |")
    print()


def compression(tmp: str) -> None:
    import OpenImageIO as oiio

    from bakery.io.imageio import quantize
    from bakery.scenes import HeightField

    f = HeightField()
    x = (np.arange(2048) + 0.5) / 2048
    X, Y = np.meshgrid(x, 1 - x)
    n = f.normal(X, Y)
    img = quantize((0.5 * n + 0.5).astype(np.float32), 16)
    print("## PNG compression of a 2048^2 16-bit normal map (filter SUB)\n")
    print("| zlib level | write s | MB |")
    print("|---|---|---|")
    for level in (0, 1, 2, 3, 6, 9):
        path = os.path.join(tmp, f"n{level}.png")
        spec = oiio.ImageSpec(2048, 2048, 3, oiio.UINT16)
        spec.attribute("png:compressionLevel", level)
        spec.attribute("png:filter", 16)
        best = None
        for _ in range(3):
            t0 = time.perf_counter()
            out = oiio.ImageOutput.create(path)
            out.open(path, spec)
            out.write_image(img)
            out.close()
            dt = time.perf_counter() - t0
            best = dt if best is None else min(best, dt)
        print(f"| {level} | {best:.3f} | {os.path.getsize(path) / 1e6:.1f} |")
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--only", choices=["mapset", "plane", "compression"])
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="bakery-mapset-")
    try:
        if args.only in (None, "mapset"):
            mapset(tmp, args.repeat)
        if args.only in (None, "plane"):
            plane(tmp, args.repeat)
        if args.only in (None, "compression"):
            compression(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
