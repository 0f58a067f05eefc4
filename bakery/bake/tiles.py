"""The bake loop: bands of texel rows rasterized in UV space, their samples' rays cast against
the high, and the hits encoded into every map, band by band on a thread pool (numpy and Embree
release the GIL). Each band writes its own rows of the images.
"""

from __future__ import annotations

import dataclasses
import os
import time
from typing import Callable, Optional

import numpy as np

from bakery.bake import encode as encode_mod
from bakery.bake.maps import Average
from bakery.bake.rays import SceneSet
from bakery.bake.raysource import RaySource
from bakery.bake.samplers import EverySample, HitSamples
from bakery.mesh import face_normals
from bakery.stages import Progress, Timer


@dataclasses.dataclass
class TileContext:
    """What every tile reads (meshes, caster) and writes (disjoint rows of the channel images)."""

    low_corners: np.ndarray  # (F, 3, k) P | N (| X: the ray source's corners) (| T | sign)
    high_faces: np.ndarray  # (Fh, 3)
    high_normals: np.ndarray  # (3, Vh) unit vertex normals, components first
    high_vertices: np.ndarray  # (Vh, 3)
    scenes: SceneSet
    source: RaySource
    front: object  # mesh units: one for all, or (G,) one per group (ignored by a cage)
    rear: object  # mesh units: one for all, or (G,) one per group
    channels: list  # the maps.Channel entries to accumulate
    images: dict  # channel name -> (H * W, width) float32, written band by band
    coverage: np.ndarray  # (H * W,) bool
    hit_mask: np.ndarray  # (H * W,) bool
    W: int
    supersample: int
    color_fn: Optional[Callable] = None  # (face, bary, point) -> linear RGB
    group: Optional[np.ndarray] = None  # (F,) group (scene) of each low triangle; None: one group
    light: Optional[object] = None  # the occluders and lights of AO, light and thickness maps (pipeline.LightSetup)
    overlap_faces: list = dataclasses.field(default_factory=list)  # (k,) arrays: low triangles whose UVs overlap
    surface: Optional[object] = None  # the high's curvature, IDs, materials and normal maps (surface.Surface)

    @property
    def interpolated(self) -> int:
        """Columns of low_corners interpolated at every sample: P | N (| X)."""
        return 6 if self.source.corners is None else 9


_TILE_COUNTS = ("samples", "rays", "misses", "backface_hits", "singular_frames", "uv_overlap_samples",
                "cage_inward_samples", "ao_rays", "shadow_rays")
_TILE_STAGES = ("sample", "raycast", "encode", "occlusion")


def run_tiles(raster, ctx: TileContext, threads, counts: dict, timer: Timer, progress: Progress) -> None:
    """Bake every band; bands run in parallel threads (numpy and Embree release the GIL).

    Stage times are thread-seconds scaled to the wall time of the whole tile phase, so the
    report's timings add up to the run's duration.
    """
    from concurrent.futures import ThreadPoolExecutor

    workers = max(1, min(threads or os.cpu_count() or 1, len(raster.bands)))
    t0 = time.perf_counter()
    stage_cpu = dict.fromkeys(_TILE_STAGES, 0.0)
    done = 0
    total = raster.H

    def merge(result):
        nonlocal done
        c, t, rows, over = result
        if over is not None and len(over):
            ctx.overlap_faces.append(over)
        for key in _TILE_COUNTS:
            if key in counts:  # the counts a bake reports (a cage's only with a cage)
                counts[key] += c[key]
        for key in _TILE_STAGES:
            stage_cpu[key] += t[key]
        done += rows
        progress("bake", done, total)

    progress("bake", 0, total)
    if workers == 1:
        for band in raster.bands:
            merge(_bake_tile(raster, band, ctx, parallel_rays=True))
    else:
        with ThreadPoolExecutor(workers) as pool:
            for result in pool.map(lambda band: _bake_tile(raster, band, ctx, parallel_rays=False), raster.bands):
                merge(result)
    wall = time.perf_counter() - t0
    cpu = sum(stage_cpu.values()) or 1.0
    for key in _TILE_STAGES:
        if stage_cpu[key] or key != "occlusion":
            timer.add(key, wall * stage_cpu[key] / cpu)


def _bake_tile(raster, band, ctx: TileContext, *, parallel_rays: bool):
    """Rasterize, cast and encode one band of texel rows; returns (counts, thread-seconds, rows)."""
    counts = dict.fromkeys(_TILE_COUNTS, 0)
    times = dict.fromkeys(_TILE_STAGES, 0.0)
    t0 = time.perf_counter()
    tile = raster.rasterize(*band)
    n = len(tile.run)
    counts["samples"] = n
    counts["uv_overlap_samples"] = tile.overlaps
    W = ctx.W
    if n == 0:
        times["sample"] = time.perf_counter() - t0
        return counts, times, band[1] - band[0], None
    # the low's attributes are affine along each run of samples; components first
    start, step = tile.affine(ctx.low_corners)
    k = ctx.interpolated
    A = tile.at_samples(start[:, :k], step[:, :k])
    P, N = A[0:3], A[3:6]
    dirs, usable, front = ctx.source.rays(P, N, A[6:9] if k > 6 else None)
    if ctx.source.is_cage:  # cage points inside the low: their rays run outward
        counts["cage_inward_samples"] = int(np.count_nonzero(encode_mod.dot3(dirs, N) < 0))
    group = None if ctx.group is None else ctx.group[tile.face]
    if front is None:
        front = ctx.front[group] if np.ndim(ctx.front) else ctx.front
    rear = ctx.rear[group] if np.ndim(ctx.rear) else ctx.rear
    t1 = time.perf_counter()
    times["sample"] = t1 - t0

    hits = ctx.scenes.closest_hits(P, dirs, front, rear, group=group, parallel=parallel_rays, components_first=True)
    t2 = time.perf_counter()
    times["raycast"] = t2 - t1
    counts["rays"] = hits.rays

    ok = hits.hit & usable
    n_ok = int(np.count_nonzero(ok))
    counts["misses"] = n - n_ok
    if n_ok < n:
        keep = np.flatnonzero(ok)
        P, N, dirs = P[:, keep], N[:, keep], dirs[:, keep]
        hf, hu, hv, hd = hits.face[keep], hits.u[keep], hits.v[keep], hits.distance[keep]
        tex = tile.texel[keep]
    else:
        keep = None
        hf, hu, hv, hd, tex = hits.face, hits.u, hits.v, hits.distance, tile.texel
    # high normal at the hit: its vertex normals interpolated, the face normal if they cancel
    tri = np.take(ctx.high_faces, hf, axis=0)
    w1, w2 = hu.astype(np.float64), hv.astype(np.float64)
    w0 = 1.0 - w1 - w2
    hn = np.empty((3, len(hf)))
    for c in range(3):
        comp = ctx.high_normals[c]
        np.multiply(w0, np.take(comp, tri[:, 0]), out=hn[c])
        hn[c] += w1 * np.take(comp, tri[:, 1])
        hn[c] += w2 * np.take(comp, tri[:, 2])
    hl = np.sqrt(encode_mod.dot3(hn, hn))
    zero = ~(hl > 1e-12)
    if zero.any():
        hn[:, zero] = face_normals(ctx.high_vertices, tri[zero])[0].T
        hl[zero] = 1.0
    hn /= hl
    back = encode_mod.dot3(hn, dirs) < 0
    counts["backface_hits"] = int(np.count_nonzero(back))

    frame = tile.at_samples(start[:, k:k + 4], step[:, k:k + 4], keep) if ctx.low_corners.shape[2] > k else None
    if ctx.source.corners is None:
        height = hd  # the rays follow the low normal
    else:  # the hit's offset from P along the low's unit normal
        height = hd * encode_mod.dot3(dirs, N) / np.sqrt(encode_mod.dot3(N, N))
    ids = None
    if any(ch.seeded for ch in ctx.channels):  # each sample's index in the K-times sample grid
        runs = tile.runs
        ids = runs.row[tile.run] * (W * ctx.supersample) + runs.j0[tile.run] + tile.offset
        ids = ids if keep is None else ids[keep]
    s = HitSamples(P=P, N=N, dirs=dirs, frame=frame, normal=hn, distance=hd, height=height, face=hf,
                   weights=(w0, w1, w2), backface=back, ids=ids, parallel=parallel_rays)
    # per-texel accumulation: every texel of the band's rows has all its samples here
    base = tile.row0 * W
    size = (tile.row1 - tile.row0) * W
    cov = np.zeros(size, bool)
    cov[tile.texel - base] = True
    ctx.coverage[base:base + size] = cov
    tex = tex - base
    one_per_texel = ctx.supersample == 1  # then every texel has at most one sample: plain scatter
    if one_per_texel:
        got = np.zeros(size, bool)
        got[tex] = True
        nhit = None
    else:
        nhit = np.bincount(tex, minlength=size)
        got = nhit > 0
    ctx.hit_mask[base:base + size] = got
    # values beyond float32 become Inf in the images: the bake reports them, not numpy here
    with np.errstate(over="ignore", invalid="ignore"):
        every = None
        occlusion = 0.0
        for ch in ctx.channels:
            if not ch.every_sample:
                t_ch = time.perf_counter()
                values = ch.sample(s, ctx, counts)
                if ch.occlusion:  # the rays of ao, light and thickness: a stage of their own
                    occlusion += time.perf_counter() - t_ch
                _accumulate(ch, values, tex, got, nhit, ctx.images[ch.name][base:base + size])
                continue
            if every is None:
                backface = np.zeros(n, bool)
                backface[keep if keep is not None else slice(None)] = back
                every = EverySample(missed=~ok, backface=backface, overlapped=tile.overlapped)
                tex_all = tile.texel - base
                n_all = None if one_per_texel else np.bincount(tex_all, minlength=size)
            _accumulate(ch, ch.sample(every, ctx, counts), tex_all, cov, n_all, ctx.images[ch.name][base:base + size])
    times["encode"] = time.perf_counter() - t2 - occlusion
    times["occlusion"] = occlusion
    return counts, times, band[1] - band[0], tile.overlap_faces


def _accumulate(ch, values: np.ndarray, tex: np.ndarray, got: np.ndarray, nhit: np.ndarray | None,
                out: np.ndarray) -> None:
    """A channel's per-sample values (width, m) into its texels `out` (size, width) float32.

    tex : (m,) the texel of each sample; got : (size,) texels with a hit; nhit : samples per
    texel (None when there is one sample per texel at most).
    """
    if nhit is None:  # at most one sample per texel: plain scatter
        if len(tex) < len(out):  # texels without a sample keep the empty value
            out[...] = ch.empty
        for k in range(len(values)):
            out[tex, k] = values[k]
        return
    out[...] = ch.empty
    size = len(out)
    if ch.average is Average.MAJORITY:  # the label most samples of the texel hold (ties: the smaller)
        lab = np.rint(values[0]).astype(np.int64)
        n = int(lab.max()) + 2 if lab.size else 1
        uniq, votes = np.unique(tex * n + (lab + 1), return_counts=True)
        t, l = np.divmod(uniq, n)
        order = np.lexsort((l, -votes, t))
        first = order[np.r_[True, t[order][1:] != t[order][:-1]]]
        out[t[first], 0] = l[first] - 1
        return
    acc = np.empty((len(values), size))
    for k in range(len(values)):
        acc[k] = np.bincount(tex, weights=values[k], minlength=size)
    if ch.average is Average.VECTOR:  # summed as vectors, then renormalized
        length = np.sqrt(encode_mod.dot3(acc, acc))
        good = got & (length > 0)
        out[good] = (acc[:, good] / length[good]).T
    else:
        out[got] = (acc[:, got] / nhit[got]).T
