#!/usr/bin/env python3
"""Benchmark `bakery bake` on the height-field plane scene (524,288-triangle high, unit quad low).

Prints a table per resolution: all-in wall time of the `bakery bake` process (start, load,
bake, save), each stage's time from its report, rays per second of the ray stage, peak
resident memory of the process, and the raw embreex throughput on the same rays in the same
run (one thread and all threads). Not a test; run by hand:

    python samples/bench_bake.py [--res 1024,2048,4096] [--repeat 3]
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

# Blender 4.2 all-in times on this 2-core machine for the same scene (from the issue)
BLENDER = {1024: 2.3, 2048: 6.4, 4096: 30.0}
TARGET = {1024: 0.5, 2048: 1 / 3, 4096: 1 / 3}
STAGES = ["load", "tangents", "sample", "raycast", "encode", "dilate", "write"]


def run_bake(high: str, low: str, out: str, res: int) -> tuple[float, float, dict]:
    """One `bakery bake` process: (wall seconds, peak RSS MiB, report)."""
    exe = shutil.which("bakery")
    cmd = ([exe] if exe else [sys.executable, "-m", "cli"]) + [
        "bake", high, "--low", low, "-o", out, "--res", str(res), "--front", "0.1", "--rear", "0.1",
        "--overwrite", "--quiet"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"bake failed: {proc.stderr.read().decode()}")
    with open(os.path.join(out, "report.json")) as fh:
        report = json.load(fh)
    return wall, usage.ru_maxrss / 1024.0, report


def raw_embree(high: str, res: int) -> tuple[float, float, int]:
    """Raw embreex throughput (rays/s) on the bake's own rays, one thread and all threads.

    The bake casts each texel's ray outward (up to --front) and then inward, only as far as
    the outward hit (or --rear); the same two batches are cast here with bare embreex calls.
    """
    from bakery.bake.rays import RayCaster
    from bakery.mesh import load_mesh

    mesh = load_mesh(high)
    caster = RayCaster(mesh.vertices, mesh.faces)
    u = (np.arange(res) + 0.5) / res
    U, V = np.meshgrid(u, 1.0 - u)
    n = res * res
    o = np.stack([U.ravel(), V.ravel(), np.zeros(n)], axis=1)
    o32 = ((o - caster.center) / caster.scale).astype(np.float32)
    up = np.tile(np.float32([0, 0, 1]), (n, 1))
    down = -up
    front = np.full(n, 0.1 / caster.scale, np.float32)
    prim, t_out, _, _, _ = caster.raw(o32, up, front)
    reach = np.where(prim >= 0, np.minimum(t_out, front), front).astype(np.float32)
    rates = []
    for parallel in (False, True):
        t0 = time.perf_counter()
        if parallel:
            caster.raw(o32, up, front)
            caster.raw(o32, down, reach)
        else:  # one embreex call per batch, on this thread
            caster._scene.run(o32, up, dists=front.copy(), output=1)
            caster._scene.run(o32, down, dists=reach.copy(), output=1)
        rates.append(2 * n / (time.perf_counter() - t0))
    caster.close()
    return rates[0], rates[1], os.cpu_count() or 1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--res", default="1024,2048,4096")
    ap.add_argument("--repeat", type=int, default=3, help="runs per resolution; the fastest is reported")
    args = ap.parse_args()
    resolutions = [int(r) for r in args.res.split(",")]
    from bakery.scenes import write_plane_scene

    tmp = tempfile.mkdtemp(prefix="bakery-bench-")
    try:
        high, low = write_plane_scene(tmp, 512)
        rows = []
        for res in resolutions:
            best = None
            for _ in range(args.repeat):
                r = run_bake(high, low, os.path.join(tmp, f"out{res}"), res)
                if best is None or r[0] < best[0]:
                    best = r
            wall, rss, report = best
            one, allt, cores = raw_embree(high, res)
            rays = report["counts"]["rays"]
            rows.append((res, wall, rss, report, one, allt, rays, cores))
        print(f"plane scene: high 524,288 triangles (binary PLY), low 2 triangles; {rows[0][7]} cores; best of {args.repeat}")
        print()
        hdr = ["res", "all-in s", "Blender s", "target s", "peak MiB"] + [f"{s} s" for s in STAGES] + [
            "rays", "bake Mray/s", "raw 1T Mray/s", "raw allT Mray/s", "ray stage / raw allT"]
        print("| " + " | ".join(hdr) + " |")
        print("|" + "---|" * len(hdr))
        for res, wall, rss, rep, one, allt, rays, cores in rows:
            t = rep["timings"]
            # the ray stage includes the BVH build; throughput is over the casting only
            rate = rep["rays"]["per_second"]
            cells = [f"{res}", f"{wall:.2f}", f"{BLENDER.get(res, float('nan')):.1f}",
                     f"{BLENDER.get(res, float('nan')) * TARGET.get(res, float('nan')):.2f}", f"{rss:.0f}"]
            cells += [f"{t.get(s, 0.0):.3f}" for s in STAGES]
            cells += [f"{rays / 1e6:.1f}M", f"{rate / 1e6:.1f}", f"{one / 1e6:.1f}", f"{allt / 1e6:.1f}",
                      f"{rate / allt:.0%}"]
            print("| " + " | ".join(cells) + " |")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
