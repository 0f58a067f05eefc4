#!/usr/bin/env python3
"""Light maps with bounced light (`bakery lightmap`): error against time, denoising, the ray rate;
prints the manual's tables (docs/).

1. The Cornell box (bakery.scenes.rooms.cornell_box: red and green walls, two white blocks, an
   emissive patch under the ceiling) at 256^2: relative RMS against a converged bake of the same
   light transport (16x the largest sample count) at 16 ... 256 samples, the bake's time, and the
   time it needs for Blender 4.2 Cycles' three RMS levels (3.2 %, 1.7 %, 0.9 %: 33 s, 144 s,
   554 s on this machine class), from the measured RMS ~ 1/sqrt(time); twice: with 4 bounces and
   no more (--no-roulette: what Cycles' bake with 4 diffuse bounces computes), and with 4
   bounces then Russian roulette (every bounce: more light than Cycles' bake holds).
2. --denoise at equal time: the denoised bake at a quarter of the samples, against the plain one.
3. The ray rate of the bakes against Embree's own on random rays in the same scene (both
   threads; through embreex and through Embree's C entry points, one ray at a time and in packets
   as wide as the tracer's, 16 or 8 rays), measured just before and just after each bake, and
   between every kernel call of the bakes (interleaved_rate).
4. Bounces and roulette: bias and time of 0..5 bounces with and without roulette against the
   converged bake (why the default is 3 and roulette).
5. A real scene: Keenan Crane's spot (its texture its albedo) on the Cornell box's floor: RMS
   against a converged bake, plain and denoised, and its bakes' ray rate (interleaved_rate).

Run by hand: python samples/bench_lightmap.py [--res 256] [--quick] [--rate-only] [--gather-only]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
CYCLES = ((0.032, 33.0), (0.017, 144.0), (0.009, 554.0))  # (relative RMS, seconds): Blender 4.2, CPU, 256^2
RATE_RUNS = 5  # bakes for the ray rate (its median)


def _bake(scene, **kw):
    from bakery.config import LightmapOptions
    from bakery.lightmap.bake import bake_lightmap

    t0 = time.perf_counter()
    r = bake_lightmap(scene, LightmapOptions(**kw))
    return r, time.perf_counter() - t0


def _rms(E, ref, cov):
    return float(np.sqrt(((E - ref)[cov] ** 2).mean()) / ref[cov].mean())


def spot_scene():
    """spot (tests/data, its texture) standing on the Cornell box's floor."""
    from bakery.io.materials import Material, Texture
    from bakery.lightmap.scene import LightScene
    from bakery.mesh import load_mesh
    from bakery.scenes.rooms import cornell_box

    data = os.path.join(HERE, "..", "tests", "data")
    from bakery.mesh import with_normals

    spot, _ = with_normals(load_mesh(os.path.join(data, "spot_triangulated.obj"), texture=False))
    v = spot.vertices.copy()
    lo, hi = v.min(0), v.max(0)
    s = 0.45 / (hi - lo).max()
    v = (v - [(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2]) * s + [0.5, 0.0, 0.55]
    box = cornell_box().mesh
    mat = Material(name="spot", base_color=(1, 1, 1, 1),
                   textures={"base_color": Texture("spot", path=os.path.join(data, "spot_texture.png"))})
    uv = np.concatenate([np.zeros((len(box.vertices), 2)), spot.uv])
    mesh = dataclasses.replace(
        box, vertices=np.concatenate([box.vertices, v]), faces=np.concatenate([box.faces, spot.faces + len(box.vertices)]),
        normals=np.concatenate([box.normals, spot.normals]), uv=uv,
        material=np.concatenate([box.material, np.full(spot.n_faces, len(box.materials))]),
        materials=box.materials + (mat,), part=np.concatenate([box.part, np.full(spot.n_faces, len(box.part_names))]),
        part_names=box.part_names + ("spot",))
    return LightScene(mesh=mesh, lights=[], path="spot_in_cornell_box")


def convergence(res, counts, roulette, gather=False, ref=None):
    """The table of RMS against time at `counts` samples, and the time for Cycles' RMS levels;
    returns (scene, the converged path-traced bake, its texels) for the next tables. With
    gather, the bakes gather finally and their error is against path tracing's converged bake
    (ref, when given: the same transport's), bias and all."""
    from bakery.lightmap.denoise import available
    from bakery.scenes.rooms import cornell_box

    scene = cornell_box()
    ref_n = 16 * counts[-1]
    if ref is None:
        ref, t_ref = _bake(scene, res=res, samples=ref_n, bounces=4, roulette=roulette, seed=12345)
    else:
        t_ref = float("nan")
    cov = ref.hit
    how = "4 bounces then Russian roulette (every bounce)" if roulette else \
        "4 bounces and no more (--no-roulette: Cycles' light transport)"
    if gather:
        how += ", final gathering (--gather)"
    took = f"{t_ref:.0f} s; " if np.isfinite(t_ref) else ""
    print(f"## Cornell box {res}^2, {how}: relative RMS against {ref_n:,} path-traced samples of the same transport "
          f"({took}its own noise taken out)\n")
    print("| samples | time s | relative RMS | M rays/s | denoised (same time: 1/4 the samples) RMS |")
    print("|---|---|---|---|---|")
    rows = []
    for n in counts:
        r, t = _bake(scene, res=res, samples=n, bounces=4, roulette=roulette, gather=gather)
        # the reference's own noise (1/16 of the variance of the largest bake) taken out
        rms = _rms(r.E, ref.E, cov)
        if rows:
            ref_var = rows[0][2] ** 2 * counts[0] / ref_n
            rms = float(np.sqrt(max(rms ** 2 - ref_var, 0.0)))
        den = ""
        if available() and n >= 16:
            d, td = _bake(scene, res=res, samples=n // 4, bounces=4, roulette=roulette, gather=gather, denoise=True)
            den = f"{_rms(d.E, ref.E, cov) * 100:.2f} % ({td:.1f} s)"
        rows.append((n, t, rms))
        print(f"| {n} | {t:.1f} | {rms * 100:.2f} % | {r.report['rays_per_second'] / 1e6:.2f} | {den} |")
    # RMS ~ c / sqrt(time): c from the largest bakes
    c = np.median([rms * np.sqrt(t) for _, t, rms in rows[-2:]])
    print("\n| Cycles RMS | Cycles s | bakery s (fit) | ratio | target (a quarter) |")
    print("|---|---|---|---|---|")
    for target, cycles_s in CYCLES:
        need = (c / target) ** 2
        print(f"| {target * 100:.1f} % | {cycles_s:.0f} | {need:.1f} | {need / cycles_s:.2f} | "
              f"{'met' if need <= cycles_s / 4 else 'not met'} |")
    print()
    return scene, ref, cov


def gathered(res, counts):
    """The final gather's tables: 4 bounces (against path tracing's converged bake of the same)."""
    _, ref, _ = convergence(res, counts, roulette=False)
    convergence(res, counts, roulette=False, gather=True, ref=ref)


def _random_rays(scene, n):
    """n random rays in the scene (origins in the box, directions uniform, 10 long) in the frame
    of a tracer's own Embree scene: (the tracer, to close; its entry points for cast_rays and
    its packets' width; the origins, directions, lengths; an output array)."""
    from bakery.lightmap.tracer import TraceOptions, Tracer

    tr = Tracer(scene, TraceOptions())
    nat = tr.caster.native()
    entry = (nat.scene, nat.intersect1, nat.occluded1, nat.intersectk, nat.occludedk)
    rng = np.random.default_rng(1)
    o = tr.caster.to_local(rng.uniform(0.05, 0.95, (n, 3))).astype(np.float32)
    d = rng.normal(size=(n, 3))
    d = (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)
    return tr, entry, nat.lanes, o, d, np.full(n, 10.0, np.float32), np.empty(n, np.int32)


def ray_rate(scene):
    """Embree's rates on 2M random rays in the scene (origins in the box, directions uniform),
    both threads: through embreex's batch calls, and through its C entry points in a compiled
    loop (kernels.cast_rays: nothing around each call, as the tracer casts its own), one ray at
    a time and in packets as wide as the tracer's (16 or 8 rays, the widest the processor traces
    natively)."""
    import numba

    from bakery.lightmap.kernels import cast_rays

    n = 2_000_000
    tr, entry, k, o, d, t, out = _random_rays(scene, n)
    w = numba.get_num_threads()
    rates = {}
    for name, fn in (("intersect", lambda: tr.caster.raw(o, d, t, output=False)),
                     ("intersect with hit data", lambda: tr.caster.raw(o, d, t)),
                     ("occluded", lambda: tr.caster.occluded_local(o, d, t * 0.3)),
                     ("native intersect", lambda: cast_rays(o, d, t, *entry, False, 0, out, w)),
                     ("native occluded", lambda: cast_rays(o, d, t * np.float32(0.3), *entry, True, 0, out, w)),
                     ("packet intersect", lambda: cast_rays(o, d, t, *entry, False, k, out, w)),
                     ("packet occluded", lambda: cast_rays(o, d, t * np.float32(0.3), *entry, True, k, out, w))):
        fn()
        t0 = time.perf_counter()
        fn()
        rates[name] = n / (time.perf_counter() - t0)
    tr.close()
    return rates, k


def ray_rate_table(scene, res, samples, n_runs):
    """The ray rate of a bake (4 bounces then roulette) against Embree's own."""
    # Embree's rates just before and just after each bake, averaged, over several bakes: this
    # machine's speed drifts by up to 1.4x over minutes, and a single measurement at another moment
    # than the bake's compares the two at different speeds
    runs = []
    for _ in range(n_runs):
        before, lanes = ray_rate(scene)
        r, _ = _bake(scene, res=res, samples=samples, bounces=4)
        after, _ = ray_rate(scene)
        rates = {k: (before[k] + after[k]) / 2 for k in before}
        runs.append((r.report["rays_per_second"] / rates["native intersect"], r, rates))
    runs.sort(key=lambda x: x[0])
    _, r, rates = runs[len(runs) // 2]  # the median run
    rate = r.report["rays_per_second"]
    c = r.report["counts"]

    def mix(i, o):
        return (c["path_shadow_rays"] + c["path_bounce_rays"]) / (c["path_bounce_rays"] / rates[i]
                                                                 + c["path_shadow_rays"] / rates[o])

    native_mix, mix_x = mix("native intersect", "native occluded"), mix("intersect", "occluded")
    print(f"## Ray rate (Cornell box, 2 threads; the median of {len(runs)} bakes, each between two "
          "measurements of Embree's)\n")
    print("| | M rays/s |\n|---|---|")
    print("| Embree intersect, its C entry point in a compiled loop (random rays) | "
          f"{rates['native intersect'] / 1e6:.2f} |")
    print(f"| Embree occluded, the same | {rates['native occluded'] / 1e6:.2f} |")
    print(f"| Embree intersect, {lanes}-ray packets of the same random rays (rtcIntersect{lanes}) | "
          f"{rates['packet intersect'] / 1e6:.2f} |")
    print(f"| Embree occluded, the same (rtcOccluded{lanes}) | {rates['packet occluded'] / 1e6:.2f} |")
    print(f"| Embree intersect through embreex's batch call | {rates['intersect'] / 1e6:.2f} |")
    print(f"| the same with u, v, tfar, Ng (what a bounce needs) | {rates['intersect with hit data'] / 1e6:.2f} |")
    print(f"| Embree occluded through embreex | {rates['occluded'] / 1e6:.2f} |")
    print(f"| Embree alone on the bake's mix ({c['path_bounce_rays']:,} bounce, {c['path_shadow_rays']:,} shadow "
          f"rays), C entry points (embreex) | {native_mix / 1e6:.2f} ({mix_x / 1e6:.2f}) |")
    print(f"| bakery lightmap ({samples} samples, all its rays) | {rate / 1e6:.2f} "
          f"({rate / rates['native intersect'] * 100:.1f} % of Embree's intersect, "
          f"{rate / rates['packet intersect'] * 100:.1f} % of its packets', "
          f"{rate / rates['intersect'] * 100:.1f} % of embreex's; {rate / native_mix * 100:.0f} % of the mix) |\n")
    print(f"Of Embree's intersect rate (C entry point) over the {len(runs)} bakes: "
          + ", ".join(f"{x[0] * 100:.1f} %" for x in runs) + f"; of its {lanes}-ray packets': "
          + ", ".join(f"{x[1].report['rays_per_second'] / x[2]['packet intersect'] * 100:.1f} %" for x in runs)
          + "; of embreex's: "
          + ", ".join(f"{x[1].report['rays_per_second'] / x[2]['intersect'] * 100:.1f} %" for x in runs) + "\n")


def interleaved_rate(scene, res, samples, n_bakes, name="Cornell box"):
    """The tracer's rays against Embree's rate at the same moments: Embree's rates (300,000
    random rays, one at a time and in packets as wide as the tracer's) measured before and after
    every kernel call of the bakes (a million paths, about half a second each), each call's time weighted by the
    mean of the two (this machine's speed changes within seconds, by more than the bakes' own
    spread, and a measurement seconds away from the rays it is compared with is not theirs)."""
    import numba

    from bakery.lightmap.kernels import cast_rays
    from bakery.lightmap.tracer import Tracer

    n = 300_000
    tr, entry, k, o, d, t, out = _random_rays(scene, n)
    w = numba.get_num_threads()

    def probe():
        rates = []
        for lanes in (0, k):
            t0 = time.perf_counter()
            cast_rays(o, d, t, *entry, False, lanes, out, w)
            rates.append(n / (time.perf_counter() - t0))
        return np.array(rates)

    probe()
    log = []
    paths = Tracer.paths

    def measured(self, *args):
        if not args[5].any():  # a call with no paths (the kernel loaded before the bake's timing)
            return paths(self, *args)
        before = probe()
        r0 = int(self.path_rays.sum())
        t0 = time.perf_counter()
        result = paths(self, *args)
        dt = time.perf_counter() - t0
        log.append((int(self.path_rays.sum()) - r0, dt, *((before + probe()) / 2)))
        return result

    Tracer.paths = measured
    bakes = []
    try:
        for _ in range(n_bakes):
            start = len(log)
            _bake(scene, res=res, samples=samples, bounces=4)
            L = np.array(log[start:])
            bakes.append((L[:, 0].sum() / (L[:, 1] * L[:, 2]).sum(), L[:, 0].sum() / (L[:, 1] * L[:, 3]).sum(),
                          L[:, 0].sum() / L[:, 1].sum(), len(L)))
    finally:
        Tracer.paths = paths
        tr.close()
    L = np.array(log)
    single, packet = L[:, 0].sum() / (L[:, 1] * L[:, 2]).sum(), L[:, 0].sum() / (L[:, 1] * L[:, 3]).sum()
    print(f"## Ray rate, interleaved ({name} {res}^2, {samples} samples, 4 bounces then roulette; {n_bakes} "
          f"bakes, Embree measured around each of their {len(L)} kernel calls)\n")
    print("| | M rays/s | bakery's share |\n|---|---|---|")
    print(f"| bakery lightmap, its rays over its kernels' time | {L[:, 0].sum() / L[:, 1].sum() / 1e6:.2f} | |")
    print(f"| Embree intersect at the same moments, one ray at a time (rtcIntersect1) | "
          f"{(L[:, 1] * L[:, 2]).sum() / L[:, 1].sum() / 1e6:.2f} | {single * 100:.1f} % |")
    print(f"| the same, {k}-ray packets of random rays (rtcIntersect{k}) | "
          f"{(L[:, 1] * L[:, 3]).sum() / L[:, 1].sum() / 1e6:.2f} | {packet * 100:.1f} % |\n")
    print("Per bake, of the single-ray rate: " + ", ".join(f"{b[0] * 100:.1f} %" for b in bakes)
          + "; of the packets': " + ", ".join(f"{b[1] * 100:.1f} %" for b in bakes)
          + "; bakery's own rate: " + ", ".join(f"{b[2] / 1e6:.2f}" for b in bakes) + " M rays/s\n")


def bounces_table(scene, ref, cov, res):
    print(f"## Bounces and roulette (Cornell box {res}^2, 256 samples): bias against the converged bake\n")
    print("| bounces | roulette | mean / converged | relative RMS | time s |")
    print("|---|---|---|---|---|")
    for b, rr in ((0, False), (1, False), (2, False), (3, False), (5, False), (0, True), (1, True), (3, True),
                  (5, True)):
        r, t = _bake(scene, res=res, samples=256, bounces=b, roulette=rr)
        print(f"| {b} | {'yes' if rr else 'no'} | {r.E[cov].mean() / ref.E[cov].mean():.4f} | "
              f"{_rms(r.E, ref.E, cov) * 100:.2f} % | {t:.1f} |")
    print()


def real_scene(res, n):
    from bakery.lightmap.denoise import available

    scene = spot_scene()
    ref, t_ref = _bake(scene, res=res, samples=16 * n, seed=9)
    cov = ref.hit
    r, t = _bake(scene, res=res, samples=n)
    g, tg = _bake(scene, res=res, samples=n, gather=True)
    line = f"| spot in the Cornell box ({scene.mesh.n_faces:,} triangles) | {res}^2 | {n} | {t:.1f} | " \
           f"{_rms(r.E, ref.E, cov) * 100:.2f} % | {_rms(g.E, ref.E, cov) * 100:.2f} % ({tg:.1f} s) |"
    if available():
        d, td = _bake(scene, res=res, samples=n // 4, denoise=True)
        line += f" {_rms(d.E, ref.E, cov) * 100:.2f} % ({td:.1f} s) |"
    print("## A real scene: relative RMS against 16x the samples (path-traced)\n")
    print("| scene | res | samples | time s | RMS | --gather: RMS (time) | denoised at 1/4 the samples (time) |")
    print("|---|---|---|---|---|---|---|")
    print(line + "\n")
    return r, ref


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--quick", action="store_true", help="64^2 and fewer samples (a check that it runs)")
    ap.add_argument("--gather-only", action="store_true", help="only the 4-bounce tables, path tracing and --gather")
    ap.add_argument("--rate-only", action="store_true", help="only the ray rate against Embree's")
    args = ap.parse_args()
    res = 64 if args.quick else args.res
    counts = (16, 64) if args.quick else (16, 64, 256)
    if args.rate_only:
        from bakery.scenes.rooms import cornell_box

        _bake(cornell_box(), res=16, samples=4)  # compiled before the first measurement
        ray_rate_table(cornell_box(), res, counts[-1], 1 if args.quick else RATE_RUNS)
        interleaved_rate(cornell_box(), res, counts[-1], 1 if args.quick else RATE_RUNS)
        interleaved_rate(spot_scene(), min(res, 128), counts[-1], 1 if args.quick else RATE_RUNS,
                         "spot in the Cornell box")
        return
    if args.gather_only:
        gathered(res, counts)
        return
    gathered(res, counts)
    scene, ref, cov = convergence(res, counts, roulette=True)
    ray_rate_table(scene, res, counts[-1], 1 if args.quick else RATE_RUNS)
    interleaved_rate(scene, res, counts[-1], 1 if args.quick else RATE_RUNS)
    bounces_table(scene, ref, cov, res)
    real_scene(min(res, 128), 64 if args.quick else 256)
    interleaved_rate(spot_scene(), min(res, 128), counts[-1], 1 if args.quick else RATE_RUNS, "spot in the Cornell box")


if __name__ == "__main__":
    main()
