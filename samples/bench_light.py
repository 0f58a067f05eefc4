#!/usr/bin/env python3
"""Light maps: the ray-count trade of ambient occlusion on a scene with a closed-form answer, and
the speed of an AO bake on a real high; prints the manual's tables (docs/).

1. A trench (a floor between two long walls of height 1, width 1): the floor's exact AO at
   distance y from a wall is ((1 - y) / sqrt((1 - y)^2 + 1) + y / sqrt(y^2 + 1)) / 2. At 256^2,
   for 16, 64, 256 and 4096 rays: bias and RMS error against the closed form, RMS against the
   4096-ray bake, and the bake time (in-process).
2. `bakery bake --maps ao` at 1024^2 with 64 rays on Keenan Crane's spot subdivided twice (Loop,
   93,696 triangles) over spot itself (5,856 triangles, its own UVs): all-in wall time of the
   process, best of 3, and peak memory, next to Blender 4.2's AO bake on this machine class (a
   figure for the dragon pair at 1024^2, 64 samples, measured elsewhere: 21.5 s; target a
   quarter of it); and what AO adds to a --quality production bake of the pair.

Run by hand: python samples/bench_light.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
BLENDER_AO_S = 21.5  # Blender 4.2 Cycles AO bake, 1024^2, 64 samples, 2 cores (the dragon pair)


def trade(res: int = 256) -> None:
    from bakery.config import BakeOptions, MapKind
    from bakery.conventions import texel_centers_uv
    from bakery.pipeline import bake_meshes
    from bakery.scenes import Trench

    trench = Trench(1.0)
    high, low = trench.high(), trench.low()
    _, v = texel_centers_uv(res, res)
    truth = trench.ao(v)[:, None]
    maps, times = {}, {}
    for rays in (16, 64, 256, 4096):
        t0 = time.perf_counter()
        r = bake_meshes(high, low, BakeOptions(width=res, height=res, maps=frozenset({MapKind.AO}), front=(0.01, False),
                                               rear=(0.01, False), ao_rays=rays, ao_distance=(1000.0, False)))
        times[rays] = time.perf_counter() - t0
        maps[rays] = r.images["ao"]
    print(f"## AO ray-count trade: trench of walls 1 high, {res}^2 ({res * res:,} samples)\n")
    print("| rays | bias | RMS vs closed form | RMS vs 4096 rays | max error | bake s | Mray/s |")
    print("|---|---|---|---|---|---|---|")
    for rays, ao in maps.items():
        e = ao - truth
        ref = np.sqrt(((ao - maps[4096]) ** 2).mean())
        print(f"| {rays} | {e.mean():+.5f} | {np.sqrt((e ** 2).mean()):.4f} | {ref:.4f} | {np.abs(e).max():.3f} | "
              f"{times[rays]:.2f} | {rays * res * res / times[rays] / 1e6:.1f} |")
    print()
    # supersampling: a texel's --ao-rays are divided between its K x K samples
    print(f"## AO with supersampling: the same trench, {res}^2, a texel's rays divided between its samples\n")
    print("| --supersample | --ao-rays | rays a sample | RMS vs closed form | bake s |")
    print("|---|---|---|---|---|")
    from bakery.bake.samplers import rays_per_sample

    for k, rays in ((1, 64), (2, 64), (4, 64), (1, 256), (4, 256)):
        t0 = time.perf_counter()
        r = bake_meshes(high, low, BakeOptions(width=res, height=res, maps=frozenset({MapKind.AO}), front=(0.01, False),
                                               rear=(0.01, False), ao_rays=rays, ao_distance=(1000.0, False),
                                               supersample=k))
        dt = time.perf_counter() - t0
        e = r.images["ao"] - truth
        print(f"| {k} | {rays} | {rays_per_sample(rays, k)} | {np.sqrt((e ** 2).mean()):.4f} | {dt:.2f} |")
    print()


def thickness_trade(res: int = 32) -> None:
    """Thickness against rays on a slab (0.2 thick), RMS against an 8192-ray bake, next to AO's
    RMS on the trench at the same counts: why thickness takes an eighth of --ao-rays."""
    from bakery.config import BakeOptions, MapKind
    from bakery.pipeline import bake_meshes
    from bakery.scenes import Slab

    slab = Slab(0.2)

    def bake(rays):
        return bake_meshes(slab.high(), slab.low(), BakeOptions(
            width=res, height=res, maps=frozenset({MapKind.THICKNESS}), front=(0.01, False), rear=(0.01, False),
            thickness_rays=rays, ao_distance=(1.0, False))).images["thickness"]

    ref = bake(8192)
    print(f"## Thickness against rays: a slab 0.2 thick, {res}^2, RMS against 8192 rays\n")
    print("| thickness rays | RMS | max error |")
    print("|---|---|---|")
    for rays in (4, 8, 16, 32, 64, 256):
        e = bake(rays) - ref
        print(f"| {rays} | {np.sqrt((e ** 2).mean()):.4f} | {np.abs(e).max():.4f} |")
    print()


def _run(cmd: list, repeat: int) -> tuple[float, float]:
    """Best all-in wall seconds of `repeat` runs of the command, and that run's peak MiB."""
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        if os.waitstatus_to_exitcode(status) != 0:
            raise SystemExit(f"bake failed: {proc.stderr.read().decode()}")
        if best is None or wall < best[0]:
            best = (wall, usage.ru_maxrss / 1024.0)
    return best


def speed(repeat: int) -> None:
    import trimesh

    from bakery.mesh import Mesh, load_mesh, save_ply

    tmp = tempfile.mkdtemp(prefix="bakery-light-")
    try:
        spot = os.path.join(HERE, "..", "tests", "data", "spot_triangulated.obj")
        m = load_mesh(spot)
        welded = trimesh.Trimesh(m.vertices, m.faces)  # positions welded across the UV seams, or Loop
        v, f = trimesh.remesh.subdivide_loop(welded.vertices, welded.faces, iterations=2)  # opens them
        high = os.path.join(tmp, "high.ply")
        save_ply(high, Mesh(vertices=v, faces=f))
        exe = shutil.which("bakery")
        bakery = [exe] if exe else [sys.executable, "-m", "cli"]
        cmd = bakery + ["bake", high, "--low", spot, "-o", os.path.join(tmp, "out"), "--res", "1024", "--maps", "ao",
                        "--ao-rays", "64", "--overwrite", "--quiet"]
        best = _run(cmd, repeat)
        with open(os.path.join(tmp, "out", "report.json")) as fh:
            rep = json.load(fh)
        ao_s = rep["timings"].get("occlusion", rep["timings"]["encode"])  # (older reports: under encode)
        rays = rep["counts"]["ao_rays"]
        print(f"## AO speed: spot subdivided ({len(f):,} triangles) onto spot (5,856), 1024^2, 64 rays, best of "
              f"{repeat}\n")
        print("| all-in s | Blender s | target s | peak MiB | texels | AO rays | AO stage s | AO Mray/s |")
        print("|---|---|---|---|---|---|---|---|")
        print(f"| {best[0]:.2f} | {BLENDER_AO_S} | {BLENDER_AO_S / 4:.2f} | {best[1]:.0f} | {rep['counts']['texels']:,} | "
              f"{rays / 1e6:.1f}M | {ao_s:.2f} | {rays / ao_s / 1e6:.1f} |")
        print()
        # what AO adds to a production bake (4x4 supersampling, 256 rays a texel)
        print("## --quality production on the same pair, 1024^2, all-in, best of", repeat, "\n")
        print("| maps | all-in s | peak MiB | AO rays |")
        print("|---|---|---|---|")
        for maps in ("normal,height", "normal,height,ao"):
            out = os.path.join(tmp, "prod")
            wall, mib = _run(bakery + ["bake", high, "--low", spot, "-o", out, "--res", "1024", "--maps", maps,
                                       "--quality", "production", "--overwrite", "--quiet"], repeat)
            with open(os.path.join(out, "report.json")) as fh:
                n = json.load(fh)["counts"].get("ao_rays", 0)
            print(f"| {maps} | {wall:.2f} | {mib:.0f} | {n / 1e6:.1f}M |")
        print()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--speed-only", action="store_true", help="only the real-high timings")
    args = ap.parse_args()
    if not args.speed_only:
        trade()
        thickness_trade()
    speed(args.repeat)


if __name__ == "__main__":
    main()
