#!/usr/bin/env python3
"""Accuracy of bakery's bakes against known answers; prints the tables of the manual (docs/).

1. MikkTSpace tangents vs Blender 4.2's on the three oracle meshes (tests/data).
2. The height-field plane (524,288-triangle high over a unit quad, analytic normals):
   angular error of the baked map per resolution and supersampling, one chart and mirrored.
3. The curved round trip: a 320-triangle xatlas-unwrapped sphere over a displaced sphere
   (327,680 triangles); the map decoded with the low's own frames vs the analytic normals,
   and the same for a flat map.

Run by hand: python samples/accuracy.py
"""

from __future__ import annotations

import os
import time

import numpy as np

from bakery.bake.verify import angle_deg

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "tests", "data")




def tangents_table():
    from bakery.bake.tangents import mikktspace

    print("| mesh | corners | max angle (deg) | corners < 0.1 deg | sign mismatches |")
    print("|---|---|---|---|---|")
    for name in ["NormalTangentTest", "xatlas_sphere_low", "spot_triangulated"]:
        d = np.load(os.path.join(DATA, f"{name}.mikktspace.npz"))
        r = mikktspace(d["corner_position"], d["corner_normal"], d["corner_uv"])
        a = angle_deg(r.tangent, d["corner_tangent"])
        print(f"| {name} | {a.size} | {a.max():.4f} | {(a < 0.1).mean():.2%} | {int((r.sign != d['corner_sign']).sum())} |")


def plane_table():
    from bakery.config import BakeOptions
    from bakery.pipeline import bake_meshes
    from bakery.scenes import HeightField, heightfield_high, unit_quad

    field = HeightField()
    high = heightfield_high(512)
    print("| res | supersample | chart | mean (deg) | p99 (deg) | max (deg) | max height err | bake s (in-process) |")
    print("|---|---|---|---|---|---|---|---|")
    for res, k, mirror in [(256, 1, False), (512, 1, False), (512, 1, True), (512, 2, False), (512, 4, False),
                           (1024, 1, False), (1024, 1, True), (1024, 2, False), (2048, 1, False)]:
        t0 = time.perf_counter()
        r = bake_meshes(high, unit_quad(mirror), BakeOptions(width=res, height=res, supersample=k,
                                                             front=(0.1, False), rear=(0.1, False)))
        dt = time.perf_counter() - t0
        # supersampled texels average the normal over the texel: compare with the texel-centre
        # truth anyway, which is what a reader of the map assumes
        n, h = field.texel_truth(res, res, mirror)
        e = angle_deg(r.normal.astype(np.float64), n)
        he = np.abs(r.height - h).max()
        print(f"| {res} | {k} | {'mirrored' if mirror else 'one'} | {e.mean():.4f} | {np.percentile(e, 99):.4f} | "
              f"{e.max():.4f} | {he:.1e} | {dt:.2f} |")


def sphere_table():
    import trimesh

    from bakery.bake.verify import decode_map, flat_map, texel_frames
    from bakery.config import BakeOptions
    from bakery.mesh import load_mesh, with_normals
    from bakery.pipeline import bake_meshes
    from bakery.scenes import BumpySphere

    surface = BumpySphere()
    ico = trimesh.creation.icosphere(subdivisions=7)
    d = np.asarray(ico.vertices, dtype=np.float64)
    high = surface.mesh(d / np.linalg.norm(d, axis=1, keepdims=True), ico.faces)
    low, _ = with_normals(load_mesh(os.path.join(DATA, "xatlas_sphere_low.obj")))
    print("| res | baked mean (deg) | baked p99 | flat mean (deg) | flat p99 | ratio flat/baked |")
    print("|---|---|---|---|---|---|")
    for res in (256, 512, 1024):
        r = bake_meshes(high, low, BakeOptions(width=res, height=res, front=(0.1, False), rear=(0.1, False)))
        fr = texel_frames(low, res, res)
        truth = surface.normal(fr.position + surface.intersect(fr.position, fr.normal, reach=0.1)[:, None] * fr.normal)
        baked = angle_deg(decode_map(fr, r.normal), truth)
        flat = angle_deg(flat_map(fr), truth)
        print(f"| {res} | {baked.mean():.4f} | {np.percentile(baked, 99):.4f} | {flat.mean():.3f} | "
              f"{np.percentile(flat, 99):.3f} | {flat.mean() / baked.mean():.0f}x |")


if __name__ == "__main__":
    print("## MikkTSpace tangents vs Blender 4.2\n")
    tangents_table()
    print("\n## Height-field plane\n")
    plane_table()
    print("\n## Curved round trip\n")
    sphere_table()
