#!/usr/bin/env python3
"""Benchmark `bakery batch`: 12 assets with -j 1, 2, 3 and 4 on this machine (the speed-up and
where it stops), against the same 12 bakes as plain `bakery bake` processes one after another
(the overhead per asset of the Dask path). Each asset: a 131,072-triangle height field over its
quad (a different field scale each), normal + height at 512^2. Not a test; run by hand:

    python samples/bench_batch.py [--assets 12] [--res 512] [--jobs 1,2,3,4]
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--assets", type=int, default=12)
    ap.add_argument("--res", type=int, default=512)
    ap.add_argument("--jobs", default="1,2,3,4")
    args = ap.parse_args()
    from bakery.mesh import Mesh, save_obj, save_ply
    from bakery.scenes import heightfield_high, unit_quad

    tmp = tempfile.mkdtemp(prefix="bakery-batch-bench-")
    bakery = [sys.executable, "-m", "cli"]
    try:
        lines = ["[defaults]", f"res = {args.res}", "front = 0.1", "rear = 0.1", ""]
        base = heightfield_high(256)
        for i in range(args.assets):
            d = os.path.join(tmp, f"a{i}")
            os.makedirs(d)
            v = base.vertices.copy()
            v[:, 2] *= 1 + 0.05 * i
            save_ply(os.path.join(d, "high.ply"), Mesh(vertices=v, faces=base.faces, normals=base.normals))
            save_obj(os.path.join(d, "low.obj"), unit_quad())
            lines += ["[[asset]]", f'name = "a{i}"', f'high = "a{i}/high.ply"', f'low = "a{i}/low.obj"', ""]
        manifest = os.path.join(tmp, "manifest.toml")
        with open(manifest, "w") as fh:
            fh.write("\n".join(lines))
        # plain: one `bakery bake` process per asset, one after another
        t0 = time.perf_counter()
        for i in range(args.assets):
            subprocess.run(bakery + ["bake", os.path.join(tmp, f"a{i}", "high.ply"), "--low",
                                     os.path.join(tmp, f"a{i}", "low.obj"), "-o", os.path.join(tmp, "plain", f"a{i}"),
                                     "--res", str(args.res), "--front", "0.1", "--rear", "0.1", "--quiet"], check=True)
        plain = time.perf_counter() - t0
        rows = []
        for j in (int(x) for x in args.jobs.split(",")):
            shutil.rmtree(os.path.join(tmp, "out"), ignore_errors=True)
            t0 = time.perf_counter()
            subprocess.run(bakery + ["batch", manifest, "-j", str(j), "--quiet"], check=True)
            wall = time.perf_counter() - t0
            with open(os.path.join(tmp, os.path.splitext(os.path.basename(manifest))[0] + ".batch.json")) as fh:
                rep = json.load(fh)
            assert rep["counts"]["baked"] == args.assets
            per_asset = sum(a["seconds"] for a in rep["assets"]) / args.assets
            rows.append((j, wall, per_asset))
        t0 = time.perf_counter()
        subprocess.run(bakery + ["batch", manifest, "--quiet"], check=True)
        skip = time.perf_counter() - t0
        print(f"{args.assets} assets (131,072-triangle highs, {args.res}^2 normal + height), {os.cpu_count()} cores")
        print()
        print("| run | all-in s | per asset s (wall / assets) | speed-up vs -j 1 | mean bake process s | overhead per asset vs plain s |")
        print("|---|---|---|---|---|---|")
        print(f"| plain bakes, one after another | {plain:.1f} | {plain / args.assets:.2f} |  |  |  |")
        base_wall = rows[0][1]
        for j, wall, per in rows:
            print(f"| batch -j {j} | {wall:.1f} | {wall / args.assets:.2f} | {base_wall / wall:.2f}x | {per:.2f} | "
                  f"{(wall - plain) / args.assets if j == 1 else float('nan'):+.2f} |".replace("+nan", ""))
        print(f"| batch again (all up to date) | {skip:.1f} |  |  |  |  |")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
