#!/usr/bin/env python3
"""Benchmark `bakery preview`'s rasterizer (all cores: the compiled loops run in parallel where
pixels are independent); prints the manual's tables (docs/). Run by hand:

    python samples/bench_preview.py

A UV sphere (lat-long) with a 1024^2 normal map and a 1024^2 colour map, trilinear filtering,
Phong with one light; time per frame at 1x and 2x2 (4 samples per pixel) supersampling, then
how time grows with triangles (at 1024^2) and with pixels (at about 100k triangles).
"""

from __future__ import annotations

import os
import time

import numpy as np


def main() -> None:
    from bakery.preview.camera import orbit
    from bakery.preview.render import Maps, RenderOptions, prepare, render
    from bakery.scenes import uv_sphere
    from bakery.scenes.procedural import fbm

    rng = np.random.default_rng(0)
    n = np.zeros((1024, 1024, 3), np.float32)
    g = fbm(np.c_[rng.random((1024 * 1024, 2)) * 8, np.zeros(1024 * 1024)], octaves=2).reshape(1024, 1024)
    n[..., 0], n[..., 1] = 0.3 * np.cos(6 * g), 0.3 * np.sin(6 * g)
    n[..., 2] = 1.0
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    color = rng.random((1024, 1024, 3)).astype(np.float32)
    maps = Maps(normal=n, color=color)

    def frame(lon, lat, w, h, k):
        mesh = uv_sphere(lon, lat)
        cam = orbit(mesh.vertices, 30, 20)
        t0 = time.perf_counter()
        prep = prepare(mesh, maps, "trilinear")  # tangents, mip chains: once per scene
        t_prep = time.perf_counter() - t0
        best = float("inf")
        for _ in range(3):  # best of 3: this machine's timings vary between runs
            t0 = time.perf_counter()
            render(prep, cam, options=RenderOptions(width=w, height=h, supersample=k, filter="trilinear"))
            best = min(best, time.perf_counter() - t0)
        return mesh.n_faces, t_prep, best

    print(f"{os.cpu_count()} cores; normal + colour maps (1024^2), trilinear, Phong; best of 3 frames")
    print()
    print("| triangles | pixels | supersampling | scene preparation s | seconds per frame |")
    print("|---|---|---|---|---|")
    rows = [(320, 160, 1024, 1024, 1), (320, 160, 1024, 1024, 2), (320, 160, 1024, 1024, 4),
            (160, 80, 1024, 1024, 1), (640, 320, 1024, 1024, 1),
            (320, 160, 512, 512, 1), (320, 160, 2048, 2048, 1)]
    for lon, lat, w, h, k in rows:
        tris, tp, dt = frame(lon, lat, w, h, k)
        print(f"| {tris:,} | {w}x{h} | {'1x' if k == 1 else f'{k}x{k}'} | {tp:.2f} | {dt:.2f} |", flush=True)
    os.environ["BAKERY_NO_JIT"] = "1"
    tris, tp, dt = frame(320, 160, 1024, 1024, 1)
    del os.environ["BAKERY_NO_JIT"]
    print(f"| {tris:,} | 1024x1024 | 1x, numpy inner loops (BAKERY_NO_JIT=1) | {tp:.2f} | {dt:.2f} |", flush=True)
    # with an AO map and a light map as well (issue 7's maps in the preview), then a bump map
    scalar = fbm(np.c_[rng.random((512 * 512, 2)) * 4, np.zeros(512 * 512)], octaves=2).reshape(512, 512)
    maps = Maps(normal=n, color=color, ao=0.5 + 0.5 * np.tanh(scalar), light=1.0 + scalar)
    tris, tp, dt = frame(320, 160, 1024, 1024, 1)
    print(f"| {tris:,} | 1024x1024 | 1x, normal + colour + AO + light maps | {tp:.2f} | {dt:.2f} |", flush=True)
    maps = Maps(color=color, bump=0.002 * scalar)
    tris, tp, dt = frame(320, 160, 1024, 1024, 1)
    print(f"| {tris:,} | 1024x1024 | 1x, colour + bump maps | {tp:.2f} | {dt:.2f} |", flush=True)
    cli_table(n, color)


def cli_table(normal, color) -> None:
    """`bakery preview` all-in from the command line (both cores), with an empty numba cache
    (the first run compiles the inner loops) and then with the cache written."""
    import shutil
    import subprocess
    import sys
    import tempfile

    from bakery.io.imageio import write_image
    from bakery.mesh import save_obj
    from bakery.scenes import uv_sphere

    tmp = tempfile.mkdtemp(prefix="bakery-preview-bench-")
    try:
        save_obj(os.path.join(tmp, "m.obj"), uv_sphere(320, 160))
        write_image(os.path.join(tmp, "n.png"), (normal * 0.5 + 0.5).astype(np.float32), bits=8)
        write_image(os.path.join(tmp, "c.png"), color, bits=8, linear=False)
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "numba-cache"))
        env.pop("BAKERY_NO_JIT", None)
        # Python's own bytecode cached, as `pip install .` leaves it (an environment that sets
        # PYTHONDONTWRITEBYTECODE recompiles bakery's modules on every run: about 0.1 s)
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        cmd = [sys.executable, "-m", "cli", "preview", os.path.join(tmp, "m.obj"), "--normal",
               os.path.join(tmp, "n.png"), "--color", os.path.join(tmp, "c.png"), "--size", "1024x1024",
               "--overwrite", "-q", "-o", os.path.join(tmp, "out.png")]

        def runs(n):
            """min / median / max seconds of n runs of cmd."""
            times = []
            for _ in range(n):
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, env=env)
                times.append(time.perf_counter() - t0)
            return f"{min(times):.2f} / {np.median(times):.2f} / {max(times):.2f}"

        print()
        print("| `bakery preview`, 101,760 triangles, 1024^2, normal + colour maps | all-in s |")
        print("|---|---|")
        print(f"| first run (empty numba cache: compiles) | {runs(1).split(' / ')[0]} |", flush=True)
        print(f"| cache written: 8 runs, min / median / max | {runs(8)} |", flush=True)
        # the same mesh as bake writes its low: a .glb with MikkTSpace TANGENTs (no tangents to make)
        from bakery.bake.tangents import mesh_tangents
        from bakery.io.export import save_glb, split_for_tangents
        from bakery.mesh import load_mesh, with_normals

        mesh, _ = with_normals(load_mesh(os.path.join(tmp, "m.obj")))
        frames = mesh_tangents(mesh)
        save_glb(os.path.join(tmp, "m.glb"), *split_for_tangents(mesh, frames.tangent, frames.sign), None)
        cmd[cmd.index(os.path.join(tmp, "m.obj"))] = os.path.join(tmp, "m.glb")
        print(f"| the same mesh as a .glb with TANGENTs (as bake writes low.glb): 8 runs | {runs(8)} |")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
