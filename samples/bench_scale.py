#!/usr/bin/env python3
"""Benchmark `bakery bake` on highs of millions of triangles: the scaling table.

Height-field highs of 0.5M, 5M and 20M triangles (binary PLY files *without normals*, as
sculpting tools export them, so the high's smooth normals are computed), over the unit quad,
at 2048^2. Prints, per size: all-in wall time of the `bakery bake` process, its stages from the
report (load = reading + the high's smooth normals; BVH build; casting), and peak resident
memory. Blender 4.2's figure for the 5M high (from issue 11, same machine class) is printed
beside it. Not a test; run by hand (about 2 minutes, 4 GB of RAM, 0.5 GB of disk):

    python samples/bench_scale.py [--sizes 512,1600,3200] [--res 2048] [--repeat 1]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile

BLENDER = {1600: (26.3, 3.2)}  # grid n -> (all-in s, peak GB), Blender 4.2 on this machine class
GOALS = {1600: "<= 1/3 of Blender's time, < 2 GB", 3200: "< 8 GB"}


def bake(high: str, low: str, out: str, res: int) -> tuple[float, float, dict]:
    from bakery.scenes.bench import timed_run

    wall, peak = timed_run(["bake", high, "--low", low, "-o", out, "--res", res, "--front", "0.1", "--rear", "0.1",
                            "--overwrite", "--quiet"], scratch=os.path.dirname(out))
    with open(os.path.join(out, "report.json")) as fh:
        return wall, peak, json.load(fh)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="512,1600,3200", help="grid sizes n (2 n^2 triangles)")
    ap.add_argument("--res", type=int, default=2048)
    ap.add_argument("--repeat", type=int, default=1, help="runs per size; the fastest is reported")
    args = ap.parse_args()
    from bakery.mesh import Mesh, save_obj, save_ply
    from bakery.scenes import heightfield_high, unit_quad

    tmp = tempfile.mkdtemp(prefix="bakery-scale-")
    try:
        low = os.path.join(tmp, "low.obj")
        save_obj(low, unit_quad())
        rows = []
        for n in (int(s) for s in args.sizes.split(",")):
            high = os.path.join(tmp, f"high{n}.ply")
            m = heightfield_high(n)
            save_ply(high, Mesh(vertices=m.vertices, faces=m.faces, name=m.name))  # no normals
            del m
            mb = os.path.getsize(high) / 1e6
            best = min((bake(high, low, os.path.join(tmp, "out"), args.res) for _ in range(args.repeat)),
                       key=lambda r: r[0])
            os.remove(high)
            rows.append((n, mb) + best)
        print(f"height-field highs (binary PLY without normals) over a 2-triangle quad, {args.res}^2, "
              f"{os.cpu_count()} cores, best of {args.repeat}")
        print()
        hdr = ["high triangles", "PLY MB", "all-in s", "load s", "BVH s", "cast s", "rest s", "peak MiB",
               "Blender 4.2 s / GB", "goal"]
        print("| " + " | ".join(hdr) + " |")
        print("|" + "---|" * len(hdr))
        for n, mb, wall, rss, rep in rows:
            t, r = rep["timings"], rep["rays"]
            bvh, cast = r["bvh_build_s"], r["cast_s"]
            rest = wall - t["load"] - bvh - cast
            blender = "%.1f / %.1f" % BLENDER[n] if n in BLENDER else ""
            cells = [f"{2 * n * n:,}", f"{mb:.0f}", f"{wall:.1f}", f"{t['load']:.1f}", f"{bvh:.1f}", f"{cast:.1f}",
                     f"{rest:.1f}", f"{rss:,.0f}", blender, GOALS.get(n, "")]
            print("| " + " | ".join(cells) + " |")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
