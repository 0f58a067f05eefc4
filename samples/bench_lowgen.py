#!/usr/bin/env python3
"""Benchmark making the low from the high alone: both orders on displaced cube spheres of about
100k, 300k and 1M triangles. Prints a table: time per stage and total, chart count,
utilization, stretch, and bake accuracy (the map decoded with the low's own frames against
the analytic normals; a flat map's error beside it). Not a test; run by hand:

    python samples/bench_lowgen.py [--sizes 100k,300k,1m] [--orders simplify-first,uv-first] [--faces 5000]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

SIZES = {"100k": 92, "300k": 159, "1m": 289}  # cube-sphere n: 12 n^2 triangles


def round_trip(out: str, res: int, surface) -> tuple[np.ndarray, np.ndarray]:
    """Angles (degrees) at every texel between the analytic normals and the written map decoded
    with the written low's frames, and the same for a flat map."""
    from bakery.bake.verify import decode_map, flat_map, texel_frames
    from bakery.conventions import decode_normal
    from bakery.io.imageio import read_image
    from bakery.mesh import load_mesh

    low = load_mesh(os.path.join(out, "low.obj"))
    img, _ = read_image(os.path.join(out, "normal.exr"))
    n = decode_normal(img)
    fr = texel_frames(low, res, res)
    truth = surface.normal(fr.position + surface.intersect(fr.position, fr.normal)[:, None] * fr.normal)

    def angle(a):
        return np.degrees(np.arccos(np.clip(np.sum(a * truth, axis=1), -1, 1)))

    return angle(decode_map(fr, n / np.linalg.norm(n, axis=2, keepdims=True))), angle(flat_map(fr))


def main() -> None:
    from bakery.config import BakeOptions, LowOptions, Order
    from bakery.io.imageio import Format
    from bakery.mesh import save_ply
    from bakery.pipeline import bake_files
    from bakery.scenes import BumpySphere, cube_sphere

    surface = BumpySphere()

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="100k,300k,1m")
    ap.add_argument("--orders", default="simplify-first,uv-first")
    ap.add_argument("--faces", type=int, default=5000)
    ap.add_argument("--res", type=int, default=1024)
    ap.add_argument("--sweep", default="", help="instead: low triangle counts to try on the first size, e.g. "
                    "1000,2500,5000,10000,20000 (simplify-first): the simplification-ratio trade")
    args = ap.parse_args()
    if args.sweep:
        return sweep(args)
    stages = ["load", "simplify", "parameterize", "tangents", "raycast", "sample", "encode", "dilate", "write"]
    print(f"low of {args.faces} triangles, {args.res}^2 maps; errors in degrees against the analytic normals")
    print()
    hdr = ["high tris", "order", "total s"] + [f"{s} s" for s in stages] + [
        "low tris", "charts", "utilization", "L2 stretch", "angle dist", "baked mean", "flat mean"]
    print("| " + " | ".join(hdr) + " |")
    print("|" + "---|" * len(hdr))
    with tempfile.TemporaryDirectory(prefix="bakery-lowgen-") as tmp:
        for size in args.sizes.split(","):
            d, faces = cube_sphere(SIZES[size])
            high = os.path.join(tmp, f"high{size}.ply")
            save_ply(high, surface.mesh(d, faces))
            for order in args.orders.split(","):
                out = os.path.join(tmp, f"{size}-{order}")
                t0 = time.perf_counter()
                rep = bake_files(high, None, out, BakeOptions(width=args.res, height=args.res, format=Format.EXR),
                                 low_options=LowOptions(faces=args.faces, order=Order(order)))
                total = time.perf_counter() - t0
                baked, flat = round_trip(out, args.res, surface)
                u = rep["uv"]
                t = rep["timings"]
                cells = [f"{len(faces):,}", order, f"{total:.1f}"] + [f"{t.get(s, 0.0):.2f}" for s in stages] + [
                    f"{rep['counts']['low_triangles']}", f"{u['chart_count']}", f"{u['utilization']:.2f}",
                    f"{u['l2_stretch']:.3f}", f"{u['angle_distortion']:.3f}", f"{baked.mean():.4f}", f"{flat.mean():.3f}"]
                print("| " + " | ".join(cells) + " |", flush=True)


def sweep(args) -> None:
    """Low triangle count against time, deviation and accuracy, on one high."""
    from bakery.config import BakeOptions, LowOptions
    from bakery.io.imageio import Format
    from bakery.mesh import save_ply
    from bakery.pipeline import bake_files
    from bakery.scenes import BumpySphere, cube_sphere

    surface = BumpySphere()
    size = args.sizes.split(",")[0]
    d, faces = cube_sphere(SIZES[size])
    print(f"simplify-first on a {len(faces):,}-triangle high, {args.res}^2 maps")
    print()
    print("| low tris | ratio | simplify s | parameterize s | total s | deviation mean | deviation max | "
          "baked mean (deg) | flat mean (deg) |")
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="bakery-sweep-") as tmp:
        high = os.path.join(tmp, "high.ply")
        save_ply(high, surface.mesh(d, faces))
        for n in (int(x) for x in args.sweep.split(",")):
            out = os.path.join(tmp, f"low{n}")
            t0 = time.perf_counter()
            rep = bake_files(high, None, out, BakeOptions(width=args.res, height=args.res, format=Format.EXR),
                             low_options=LowOptions(faces=n))
            total = time.perf_counter() - t0
            baked, flat = round_trip(out, args.res, surface)
            dev = rep["uv"]["simplification_deviation"]
            t = rep["timings"]
            print(f"| {rep['counts']['low_triangles']} | {rep['counts']['low_triangles'] / len(faces):.3f} | "
                  f"{t['simplify']:.2f} | {t['parameterize']:.2f} | {total:.1f} | {dev['mean']:.2e} | {dev['max']:.2e} | "
                  f"{baked.mean():.4f} | {flat.mean():.3f} |", flush=True)


if __name__ == "__main__":
    main()
