#!/usr/bin/env python3
"""Measurements for the map tools; prints the manual's tables (docs/). Run by hand:

    python samples/bench_maps.py

1. Filtered mips against rebaked mips, per level, on the demo scene (noise-displaced sphere
   over a UV sphere) at 1024: how far the cheap chain is from ray casting every level anew.
2. Height to normal: mean / max angular error per kernel and resolution on an analytic height
   field, and the time per call.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time

import numpy as np

from bakery.bake.verify import angle_deg

HERE = os.path.dirname(os.path.abspath(__file__))




def mips_table(res: int = 1024) -> None:
    from bakery.bake.mips import MipKind, build_chain
    from bakery.config import BakeOptions, MapKind
    from bakery.mesh import load_mesh
    from bakery.pipeline import bake_meshes
    from bakery.scenes.demo import write_demo_scene

    with tempfile.TemporaryDirectory() as tmp:
        high_p, low_p = write_demo_scene(tmp)
        high, low = load_mesh(high_p), load_mesh(low_p)
    opts = dict(width=res, height=res, maps=frozenset({MapKind.NORMAL, MapKind.HEIGHT}), mips=True)
    t0 = time.perf_counter()
    f = bake_meshes(high, low, BakeOptions(**opts))
    normal_chain = build_chain(f.normal, f.coverage, MipKind.NORMAL)
    height_chain = build_chain(f.height[:, :, None], f.coverage, MipKind.HEIGHT)
    t_filter = time.perf_counter() - t0
    t0 = time.perf_counter()
    r = bake_meshes(high, low, BakeOptions(**opts, mip_mode="rebake"))
    t_rebake = time.perf_counter() - t0
    print(f"demo scene at {res}: filtered chain {t_filter:.1f} s all-in, rebaked chain {t_rebake:.1f} s all-in")
    print()
    print("| level | size | rebake supersampling | normal mean diff (deg) | normal p99 (deg) | height mean diff | height max diff |")
    print("|---|---|---|---|---|---|---|")
    for lvl, ((maps, cov), nf, hf) in enumerate(zip(r.rebaked, normal_chain[1:], height_chain[1:]), start=1):
        inside = cov > 0
        d = angle_deg(nf.data[inside].astype(np.float64), maps["normal"][inside].astype(np.float64))
        dh = np.abs(hf.data[..., 0][inside] - maps["height"][inside])
        h, w = cov.shape
        print(f"| {lvl} | {w}x{h} | {1 << lvl}x{1 << lvl} | {d.mean():.3f} | {np.percentile(d, 99):.3f} | "
              f"{dh.mean():.2e} | {dh.max():.2e} |")


def height_table() -> None:
    sys.path.insert(0, os.path.join(HERE, "..", "tests"))
    from test_maps import field

    from bakery.bake.heightmap import Kernel, height_to_normal

    print("| kernel | res | mean (deg) | max (deg) | ms per call |")
    print("|---|---|---|---|---|")
    for kernel in Kernel:
        for res in (256, 512, 1024, 2048):
            h, truth = field(res)
            t0 = time.perf_counter()
            n = height_to_normal(h, kernel=kernel, wrap=True)
            dt = time.perf_counter() - t0
            e = angle_deg(n.astype(np.float64), truth)
            print(f"| {kernel.value} | {res} | {e.mean():.5f} | {e.max():.5f} | {dt * 1e3:.0f} |")


if __name__ == "__main__":
    print("## Filtered vs rebaked mips\n")
    mips_table()
    print("\n## Height to normal\n")
    height_table()
