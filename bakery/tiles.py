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

from . import bake as encode_mod
from .conventions import FLAT_NORMAL
from .mesh import face_normals
from .rays import RayCaster
from .stages import Progress, Timer


@dataclasses.dataclass
class TileContext:
    """What every tile reads (meshes, caster) and writes (disjoint rows of the images)."""

    low_corners: np.ndarray  # (F, 3, 6|10) P, N (, T, sign)
    high_faces: np.ndarray  # (Fh, 3)
    high_normals: np.ndarray  # (3, Vh) unit vertex normals, components first
    high_vertices: np.ndarray  # (Vh, 3)
    caster: RayCaster
    front: float
    rear: float
    want_normal: bool
    normal_img: Optional[np.ndarray]
    height_img: np.ndarray
    coverage: np.ndarray
    hit_mask: np.ndarray
    W: int
    supersample: int
    color_fn: Optional[Callable] = None  # (face, bary, point) -> linear RGB
    color_img: Optional[np.ndarray] = None


_TILE_COUNTS = ("samples", "rays", "misses", "backface_hits", "singular_frames", "uv_overlap_samples")
_TILE_STAGES = ("sample", "raycast", "encode")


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
        c, t, rows = result
        for key in _TILE_COUNTS:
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
        return counts, times, band[1] - band[0]
    # the low's P | N (| T | sign) are affine along each run of samples; components first
    start, step = tile.affine(ctx.low_corners)
    PN = tile.at_samples(start[:, :6], step[:, :6])
    P, N = PN[0:3], PN[3:6]
    nlen = np.sqrt(encode_mod.dot3(N, N))
    dirs = N / np.where(nlen > 0, nlen, 1.0)
    t1 = time.perf_counter()
    times["sample"] = t1 - t0

    hits = ctx.caster.closest_hits(P, dirs, ctx.front, ctx.rear, parallel=parallel_rays, components_first=True)
    t2 = time.perf_counter()
    times["raycast"] = t2 - t1
    counts["rays"] = hits.rays

    ok = hits.hit & (nlen > 0)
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
    counts["backface_hits"] = int(np.count_nonzero(encode_mod.dot3(hn, dirs) < 0))

    col = None
    if ctx.color_fn is not None:
        hit_points = (P + hd * dirs).T  # on the high, object space
        hb = np.stack([w0, w1, w2], axis=1)
        col = ctx.color_fn(hf, hb, hit_points)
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
        hrow = np.zeros(size, np.float32)
        hrow[tex] = hd
    else:
        nhit = np.bincount(tex, minlength=size)
        got = nhit > 0
        hsum = np.bincount(tex, weights=hd, minlength=size)
        hrow = np.zeros(size, np.float32)
        hrow[got] = hsum[got] / nhit[got]
    ctx.hit_mask[base:base + size] = got
    ctx.height_img.reshape(-1)[base:base + size] = hrow
    if col is not None:
        cout = ctx.color_img.reshape(-1, 3)[base:base + size]
        cout[...] = 0.0
        if one_per_texel:
            cout[tex] = col
        else:  # supersamples averaged in linear light
            for k in range(3):
                cs = np.bincount(tex, weights=col[:, k], minlength=size)
                cout[got, k] = cs[got] / nhit[got]
    if ctx.want_normal:
        frame = tile.at_samples(start[:, 6:10], step[:, 6:10], keep)  # T | sign
        c, singular = encode_mod.tangent_space(hn, N, frame[0:3], np.where(frame[3] >= 0, 1.0, -1.0))
        counts["singular_frames"] = singular
        out = ctx.normal_img.reshape(-1, 3)[base:base + size]
        if one_per_texel:
            if len(tex) < size:
                out[...] = FLAT_NORMAL
            for k in range(3):
                out[tex, k] = c[k]
        else:
            # supersamples averaged as vectors, then renormalized
            acc = np.empty((3, size))
            for k in range(3):
                acc[k] = np.bincount(tex, weights=c[k], minlength=size)
            length = np.sqrt(encode_mod.dot3(acc, acc))
            good = got & (length > 0)
            out[...] = FLAT_NORMAL
            out[good] = (acc[:, good] / length[good]).T
    times["encode"] = time.perf_counter() - t2
    return counts, times, band[1] - band[0]

