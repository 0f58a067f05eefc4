"""Plan and run a bake: load -> tangents -> (per tile: sample -> raycast -> encode) -> dilate -> write.

Only the stages the requested maps need are run: a height-only bake computes no tangents.
The library never prints; it logs and reports progress through a callback
``progress(stage, done, total)``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import time
from typing import Callable, Optional

import numpy as np

from . import bake as encode_mod
from .config import BakeOptions, LowOptions, MapKind, Order
from .conventions import FLAT_NORMAL, Convention, encode_normal, resolve_distance
from .dilate import FillPlan
from .errors import BakeryError, InputError, OutputError
from .imageio import Format, write_image
from .mesh import Mesh, face_normals, load_mesh, validate, with_normals, zero_area_faces
from .rays import RayCaster
from .tangents import mesh_tangents
from .sampling import sample_bilinear
from .texels import UVRaster
from .texels import interpolate as _interp

log = logging.getLogger(__name__)

Progress = Callable[[str, int, int], None]


def _no_progress(stage: str, done: int, total: int) -> None:
    pass


@dataclasses.dataclass
class BakeResult:
    """Maps and diagnostics of a bake (arrays row 0 = top of the image).

    normal : (H, W, 3) float32 tangent-space unit vectors (not encoded), or None
    height : (H, W) float32 signed distance in mesh units, or None
    coverage : (H, W) bool texels inside a chart
    hit : (H, W) bool texels with at least one ray hit
    report : dict, the JSON report
    """

    normal: Optional[np.ndarray]
    height: Optional[np.ndarray]
    coverage: np.ndarray
    hit: np.ndarray
    report: dict
    low: Optional[Mesh] = None  # the low as baked (with its normals)
    tangent: Optional[np.ndarray] = None  # (F, 3, 3) MikkTSpace tangents the map encodes
    sign: Optional[np.ndarray] = None  # (F, 3)
    color: Optional[np.ndarray] = None  # (H, W, 3) float32 linear-light colour
    rebaked: Optional[list] = None  # per level >= 1: (maps dict, coverage) baked at that size


class _Timer:
    def __init__(self):
        self.t: dict[str, float] = {}

    def add(self, stage: str, seconds: float) -> None:
        self.t[stage] = self.t.get(stage, 0.0) + seconds

    def stage(self, name: str):
        timer = self

        class _Ctx:
            def __enter__(self):
                self.t0 = time.perf_counter()

            def __exit__(self, *exc):
                timer.add(name, time.perf_counter() - self.t0)

        return _Ctx()


def output_paths(outdir: str, options: BakeOptions, *, with_low: bool = False) -> dict[str, str]:
    """Files a bake writes in outdir, by name; with_low adds the low mesh files."""
    out = {}
    if MapKind.NORMAL in options.maps:
        out["normal"] = os.path.join(outdir, "normal" + options.format.suffix)
    if MapKind.HEIGHT in options.maps:
        out["height"] = os.path.join(outdir, "height.exr")
    if MapKind.BUMP in options.maps:
        out["bump"] = os.path.join(outdir, "bump.png")
    if MapKind.COLOR in options.maps:
        out["color"] = os.path.join(outdir, "color.png")
    if options.mips:
        from .mips import level_sizes

        n = len(level_sizes(options.height, options.width))
        for name in [k for k in ("normal", "height", "bump", "color") if k in out]:
            base, ext = os.path.splitext(out[name])
            if options.mip_container == "exr":
                out[f"{name}_mips"] = base + "_mips.exr"
            else:
                for lvl in range(1, n):
                    out[f"{name}_mip{lvl}"] = f"{base}_mip{lvl}{ext}"
    if options.preview:
        out["preview"] = os.path.join(outdir, "preview.png")
        out["preview_json"] = os.path.join(outdir, "preview.json")
    if with_low:
        out["low_glb"] = os.path.join(outdir, "low.glb")
        out["low_obj"] = os.path.join(outdir, "low.obj")
        out["low_mtl"] = os.path.join(outdir, "low.mtl")
    out["report"] = os.path.join(outdir, "report.json")
    return out


def _uv_options(low_options: LowOptions, resolution: int):
    """The parameterization options a bake at `resolution` texels asks for."""
    from .uv import UVMethod, UVOptions

    return UVOptions(method=UVMethod(low_options.uv), resolution=resolution, padding=low_options.chart_padding,
                     texels_per_unit=low_options.texels_per_unit, timeout=low_options.uv_timeout)


def make_low(high: Mesh, low_options: LowOptions, resolution: int, timer: _Timer, progress: Progress = _no_progress
             ) -> tuple[Mesh, dict]:
    """A game-ready low from the high alone: simplified, with charts and smooth normals.

    Returns the low and the report's `uv` section (what was done, repairs, parameterization).
    """
    from .simplify import components, repair, simplify_fast, simplify_with_uv, target_faces
    from .uv import make_overlap_free, parameterize

    info: dict = {"order": low_options.order.value}
    uvo = _uv_options(low_options, resolution)
    progress("simplify", 0, 1)
    with timer.stage("simplify"):
        clean, repairs = repair(high)
        repairs["parts"] = components(clean)
        info["repairs"] = repairs
        target = target_faces(clean.n_faces, low_options.faces, low_options.ratio)
        info["target_faces"] = target
    if low_options.order is Order.SIMPLIFY_FIRST:
        with timer.stage("simplify"):
            low = simplify_fast(clean, target)
        progress("simplify", 1, 1)
        progress("parameterize", 0, 1)
        with timer.stage("parameterize"):
            low, pinfo = parameterize(low, uvo)
        progress("parameterize", 1, 1)
    else:
        progress("parameterize", 0, 1)
        with timer.stage("parameterize"):
            from .mesh import smooth_vertex_normals

            clean = dataclasses.replace(clean, normals=smooth_vertex_normals(clean.vertices, clean.faces))
            charted, pinfo = parameterize(clean, uvo)
        progress("parameterize", 1, 1)
        with timer.stage("simplify"):
            low = simplify_with_uv(charted, target)
        progress("simplify", 1, 1)
        with timer.stage("parameterize"):
            low, pinfo = make_overlap_free(low, uvo, pinfo)
    info["parameterization"] = pinfo
    return dataclasses.replace(low, name="low (generated)"), info


def bake_meshes(high: Mesh, low: Mesh, options: BakeOptions, *, progress: Progress = _no_progress, timer: _Timer | None = None) -> BakeResult:
    """Bake maps of `high` onto `low` (which must have UVs). Pure: no files touched."""
    timer = timer or _Timer()
    warnings: list[str] = []
    validate(high, what="high mesh")
    validate(low, need_uv=True, what="low mesh")
    want_normal = MapKind.NORMAL in options.maps
    H, W, K = options.height, options.width, options.supersample

    # preparing the meshes (normals, degenerate faces) is part of loading them
    with timer.stage("load"):
        if low.normals is None:
            warnings.append(
                "low mesh has no normals: computed angle-weighted smooth normals; export the low with these normals "
                "so the engine shades with the same ones"
            )
        low, bad_low_n = with_normals(low)
        high, bad_high_n = with_normals(high)
        if bad_low_n or bad_high_n:
            warnings.append(f"{bad_low_n + bad_high_n} zero-length vertex normals replaced")

        # degenerate triangles: zero 3D area, or zero UV area on the low (nothing to rasterize)
        _, low_area = face_normals(low.vertices, low.faces)
        uvt = low.uv[low.faces]
        uv_area = (uvt[:, 1, 0] - uvt[:, 0, 0]) * (uvt[:, 2, 1] - uvt[:, 0, 1]) - (uvt[:, 2, 0] - uvt[:, 0, 0]) * (uvt[:, 1, 1] - uvt[:, 0, 1])
        low_deg = ~(low_area > 0) | ~(np.abs(uv_area) > 0)
        high_deg = zero_area_faces(high.vertices, high.faces)
        counts = {
            "texels": 0,
            "samples": 0,
            "rays": 0,
            "misses": 0,
            "miss_texels": 0,
            "backface_hits": 0,
            "degenerate_triangles": int(low_deg.sum() + high_deg.sum()),
            "degenerate_low_triangles": int(low_deg.sum()),
            "degenerate_high_triangles": int(high_deg.sum()),
            "singular_frames": 0,
            "uv_overlap_samples": 0,
            "low_triangles": low.n_faces,
            "high_triangles": high.n_faces,
        }

    tangent = sign = None
    if want_normal:
        progress("tangents", 0, 1)
        with timer.stage("tangents"):
            frames = mesh_tangents(low)
            tangent, sign = frames.tangent, frames.sign
            counts["tangent_fallback_corners"] = frames.fallback_corners
        progress("tangents", 1, 1)

    with timer.stage("load"):
        diag = high.diagonal()

    progress("bvh", 0, 1)
    t_bvh = time.perf_counter()
    caster = RayCaster(high.vertices, high.faces, threads=options.threads)
    bvh_s = time.perf_counter() - t_bvh
    timer.add("raycast", bvh_s)  # the BVH build is part of the ray stage
    progress("bvh", 1, 1)
    deviation = None
    if options.front is None or options.rear is None:
        from .simplify import deviation as measure

        with timer.stage("raycast"):
            deviation = measure(high, low, caster=caster)
        auto = max(1.5 * deviation["max"], 1e-3 * diag)
        if deviation["miss_fraction"] > 0:
            auto = max(auto, 0.1 * diag)  # parts of the low are farther: search as far as measured
    front = resolve_distance(options.front, diag) if options.front is not None else auto
    rear = resolve_distance(options.rear, diag) if options.rear is not None else auto
    want_color = MapKind.COLOR in options.maps
    color_fn = _color_source(high, options) if want_color else None
    with timer.stage("sample"):
        # per-corner attributes gathered once: low P | N (| T | sign), high normals
        low_parts = [low.vertices[low.faces], low.normals[low.faces]]
        if want_normal:
            low_parts += [tangent, sign[:, :, None]]
        low_corners = np.ascontiguousarray(np.concatenate(low_parts, axis=2))
    level_args = dict(low=low, low_corners=low_corners, high=high, caster=caster,
                      front=front, rear=rear, want_normal=want_normal, color_fn=color_fn, options=options,
                      timer=timer)
    try:
        maps, coverage, hit_mask = _bake_level(H, W, K, counts, progress=progress, **level_args)
        rebaked = None
        if options.mips and options.mip_mode == "rebake":
            from .mips import level_sizes

            rebaked = []
            for lvl, (h, w) in enumerate(level_sizes(H, W)[1:], start=1):
                # supersampling that covers the level's texel footprint in level-0 samples: every
                # level costs about what level 0 did
                k_l = K * (1 << lvl)
                sub = dict.fromkeys(counts, 0)
                with timer.stage("rebake"):
                    m, cov_l, hit_l = _bake_level(h, w, k_l, sub, progress=_no_progress, **level_args)
                    rebaked.append((_dilate(m, cov_l, hit_l, options.padding), cov_l))
    finally:
        caster.close()

    counts["texels"] = int(coverage.sum())
    counts["miss_texels"] = int((coverage & ~hit_mask).sum())
    if counts["texels"] == 0:
        raise BakeryError("the low mesh's UVs cover no texel of the map (are its UVs inside 0..1?)")
    if not hit_mask.any():
        raise BakeryError(
            f"no ray hit the high mesh ({counts['samples']} samples, front {front:g}, rear {rear:g} mesh units): "
            "are HIGH and LOW aligned? try larger --front/--rear"
        )
    if counts["miss_texels"]:
        warnings.append(f"{counts['miss_texels']} texels inside charts had no hit and were filled from neighbours")
    if counts["uv_overlap_samples"]:
        warnings.append(f"{counts['uv_overlap_samples']} samples are covered by overlapping UV triangles")

    hvals = maps["height"][hit_mask]
    height_stats = {"min": float(hvals.min()), "max": float(hvals.max()), "units": "mesh"}

    progress("dilate", 0, 1)
    with timer.stage("dilate"):
        maps = _dilate(maps, coverage, hit_mask, options.padding)
    progress("dilate", 1, 1)

    cast_s = timer.t["raycast"] - bvh_s
    report = {
        "settings": options.to_dict() | {"front_units": front, "rear_units": rear, "high_diagonal": diag},
        "rays": {"bvh_build_s": bvh_s, "cast_s": cast_s, "per_second": counts["rays"] / cast_s if cast_s > 0 else 0.0},
        "deviation": deviation,
        "timings": dict(timer.t),
        "counts": counts,
        "height": height_stats,
        "warnings": warnings,
    }
    if MapKind.BUMP in options.maps:
        lo, hi = height_stats["min"], height_stats["max"]
        scale = hi - lo if hi > lo else 1.0
        report["bump"] = {"offset": lo, "scale": scale, "meaning": "height = offset + scale * bump"}
    return BakeResult(
        normal=maps.get("normal"),
        height=maps["height"] if (MapKind.HEIGHT in options.maps or MapKind.BUMP in options.maps) else None,
        coverage=coverage,
        hit=hit_mask,
        report=report,
        low=low,
        tangent=tangent,
        sign=sign,
        color=maps.get("color"),
        rebaked=rebaked,
    )


def _bake_level(H, W, K, counts, *, low, low_corners, high, caster, front, rear, want_normal,
                color_fn, options, timer, progress):
    """Cast and encode one map size: ({'normal', 'height', 'color'}: arrays, coverage, hit)."""
    maps = {"height": np.zeros((H, W), np.float32)}
    if want_normal:
        maps["normal"] = np.zeros((H, W, 3), np.float32)
    if color_fn is not None:
        maps["color"] = np.zeros((H, W, 3), np.float32)
    coverage = np.zeros(H * W, bool)
    hit_mask = np.zeros(H * W, bool)
    with timer.stage("sample"):
        raster = UVRaster(low.uv[low.faces], H, W, supersample=K, max_samples=options.tile_samples)
    ctx = _TileContext(low_corners, high.faces, np.ascontiguousarray(high.normals.T), high.vertices, caster, front,
                       rear, want_normal,
                       maps.get("normal"), maps["height"], coverage, hit_mask, W, K, color_fn, maps.get("color"))
    _run_tiles(raster, ctx, options.threads, counts, timer, progress)
    return maps, coverage.reshape(H, W), hit_mask.reshape(H, W)


def _dilate(maps: dict, coverage: np.ndarray, hit: np.ndarray, padding: int) -> dict:
    """Pad every map outward from the texels that were hit; misses inside charts are filled too."""
    plan = FillPlan(hit, radius=padding, must_fill=coverage & ~hit)  # one distance transform for all maps
    out = {}
    for name, img in maps.items():
        bg = FLAT_NORMAL if name == "normal" else 0.0
        arr = img if img.ndim == 3 else img[:, :, None]
        filled = plan.apply(arr, bg)
        out[name] = filled if img.ndim == 3 else filled[:, :, 0]
    return out


def _color_source(high: Mesh, options: BakeOptions):
    """A function (face (n,), bary (n, 3), point (n, 3)) -> linear RGB (n, 3) for the colour map."""
    from . import procedural
    from .config import ColorSource

    src = options.color_source
    if src is ColorSource.AUTO:
        src = ColorSource.TEXTURE if high.texture is not None and high.uv is not None else (
            ColorSource.VERTEX if high.colors is not None else None)
        if src is None:
            raise InputError(f"{high.name}: --maps color needs a base-colour texture with UVs, vertex colours, "
                             "or a procedural --color-source")
    if src is ColorSource.TEXTURE:
        if high.texture is None or high.uv is None:
            raise InputError(f"{high.name}: has no base-colour texture with UVs for --color-source texture")
        from .mips import srgb_to_linear

        tex = srgb_to_linear(high.texture).astype(np.float32)
        uvc = high.uv[high.faces]
        return lambda f, b, p: sample_bilinear(tex, _interp(uvc, f, b))
    if src is ColorSource.VERTEX:
        if high.colors is None:
            raise InputError(f"{high.name}: has no vertex colours for --color-source vertex")
        cc = high.colors[high.faces]
        return lambda f, b, p: _interp(cc, f, b)
    params = dict(frequency=options.color_frequency, amplitude=options.color_amplitude, phase=options.color_phase,
                  seed=options.seed)
    return lambda f, b, p: procedural.solid_color(src.value, p, **params)


@dataclasses.dataclass
class _TileContext:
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


def _run_tiles(raster, ctx: _TileContext, threads, counts: dict, timer: _Timer, progress: Progress) -> None:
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


def _bake_tile(raster, band, ctx: _TileContext, *, parallel_rays: bool):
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


def check_outputs(outdir: str, options: BakeOptions, overwrite: bool, *, with_low: bool = False) -> dict[str, str]:
    """Paths to write; raises OutputError if any exists and overwrite is off."""
    paths = output_paths(outdir, options, with_low=with_low)
    if os.path.exists(outdir) and not os.path.isdir(outdir):
        raise OutputError(f"output {outdir} exists and is not a directory")
    existing = [p for p in paths.values() if os.path.exists(p)]
    if existing and not overwrite:
        raise OutputError(f"{existing[0]} exists (use --overwrite to replace it)")
    return paths


def write_result(result: BakeResult, paths: dict[str, str], options: BakeOptions, timer: _Timer,
                 high: Mesh | None = None) -> None:
    """Write maps and the report; every file atomically."""
    os.makedirs(os.path.dirname(paths["report"]) or ".", exist_ok=True)
    jobs = []
    if result.normal is not None:
        rgb = encode_normal(result.normal, options.convention)
        jobs.append(dict(
            path=paths["normal"], image=rgb, bits=_file_bits("normal", paths["normal"], options),
            linear=True, dither=options.format is Format.PNG8,
            metadata={"bakery:kind": "tangent-space normal", "bakery:convention": options.convention.value},
        ))
    if "height" in paths:
        jobs.append(dict(
            path=paths["height"], image=result.height, bits=_file_bits("height", paths["height"], options), linear=True,
            metadata={"bakery:kind": "height", "bakery:units": "mesh", "bakery:min": result.report["height"]["min"],
                      "bakery:max": result.report["height"]["max"]},
        ))
    if "bump" in paths:
        b = result.report["bump"]
        jobs.append(dict(
            path=paths["bump"], image=_bump(result.height, result.report), bits=_file_bits("bump", paths["bump"], options),
            linear=True,
            metadata={"bakery:kind": "bump", "bakery:height_offset": b["offset"], "bakery:height_scale": b["scale"],
                      "bakery:units": "mesh"},
        ))
    if "color" in paths:
        from .mips import linear_to_srgb

        jobs.append(dict(path=paths["color"], image=linear_to_srgb(result.color).astype(np.float32),
                         bits=_file_bits("color", paths["color"], options), linear=False, dither=True, metadata={"bakery:kind": "color"}))
    if options.mips:
        with timer.stage("mips"):
            jobs += _mip_jobs(result, paths, options)
    with timer.stage("write"):
        # files are encoded in parallel (OpenImageIO releases the GIL)
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max(1, len(jobs))) as pool:
            for f in [pool.submit(_write_job, dict(j)) for j in jobs]:
                f.result()
    if "low_glb" in paths:
        with timer.stage("write"):
            _write_low(result, paths, options)
    if "preview" in paths:
        with timer.stage("preview"):
            _write_preview(result, paths, high)
    result.report["timings"] = dict(timer.t)
    result.report["outputs"] = {k: os.path.basename(v) for k, v in paths.items()}
    write_json(paths["report"], result.report)


def _write_job(job: dict) -> None:
    from .imageio import write_mipmapped_exr

    levels = job.pop("levels", None)
    if levels is not None:
        job.pop("image")
        job.pop("dither", None)
        write_mipmapped_exr(job.pop("path"), levels, **job)
    else:
        write_image(job.pop("path"), job.pop("image"), **job)


def _mip_jobs(result: BakeResult, paths: dict[str, str], options: BakeOptions) -> list[dict]:
    """Build every map's chain (or take the rebaked levels) and describe the files to write."""
    from .mips import MipKind, build_chain, linear_to_srgb, padding_levels

    jobs = []
    sources = {}
    if result.normal is not None and "normal" in paths:
        sources["normal"] = (MipKind.NORMAL, result.normal)
    if "height" in paths:
        sources["height"] = (MipKind.HEIGHT, result.height)
    if "bump" in paths:
        sources["bump"] = (MipKind.BUMP, _bump(result.height, result.report))
    if "color" in paths:
        sources["color"] = (MipKind.COLOR, linear_to_srgb(result.color))
    levels_report = {}
    for name, (kind, img) in sources.items():
        if options.mip_mode == "rebake":
            chain = _rebaked_chain(result, name, options)
        else:
            chain = build_chain(img, result.coverage, kind, padding=options.padding,
                                normal_variance=options.normal_variance)
        levels_report[name] = len(chain)
        encoded = [_encode_level(name, lvl, options) for lvl in chain]
        if options.mip_container == "exr":
            path = paths[f"{name}_mips"]
            jobs.append(dict(path=path, image=None, levels=encoded, bits=_file_bits(name, path, options),
                             linear=name != "color", metadata={"bakery:kind": name}))
        else:
            for i, data in enumerate(encoded[1:], start=1):
                jobs.append(dict(path=paths[f"{name}_mip{i}"], image=data, bits=_file_bits(name, paths[name], options),
                                 linear=name != "color", dither=name == "color",
                                 metadata={"bakery:kind": name, "bakery:mip_level": i}))
    result.report["mips"] = {"mode": options.mip_mode, "container": options.mip_container, "levels": levels_report,
                             "padding_survives_levels": padding_levels(options.padding)}
    n = max(levels_report.values()) if levels_report else 0
    if n > padding_levels(options.padding):
        result.report["warnings"].append(
            f"padding of {options.padding} texels keeps charts clear for {padding_levels(options.padding)} of {n} mip "
            "levels when an engine builds mips itself; bakery's own chain pads every level")
    return jobs


def _bump(height: np.ndarray, report: dict) -> np.ndarray:
    """Heights normalized to 0..1 with the report's bump offset and scale."""
    b = report["bump"]
    return (height - b["offset"]) / b["scale"]


def _rebaked_chain(result: BakeResult, name: str, options: BakeOptions):
    """Level 0 and the rebaked levels of one map, as a chain."""
    from .mips import MipLevel, linear_to_srgb

    chain = []
    level0 = {"normal": result.normal, "height": result.height, "color": result.color}
    for maps, cov in [(level0, result.coverage)] + (result.rebaked or []):
        if name == "bump":
            data = _bump(maps["height"], result.report)
        elif name == "color":
            data = linear_to_srgb(maps["color"])
        else:
            data = maps[name]
        data = np.asarray(data, dtype=np.float32)
        chain.append(MipLevel(data=data if data.ndim == 3 else data[:, :, None], coverage=cov.astype(np.float32)))
    return chain


def _encode_level(name: str, level, options: BakeOptions) -> np.ndarray:
    """A level's pixels as written: normals encoded (alpha = length with variance), others as they are."""
    data = level.data
    if name == "normal":
        rgb = encode_normal(data, options.convention)
        if level.length is not None:
            return np.concatenate([rgb, level.length[:, :, None].astype(np.float32)], axis=2)
        return rgb
    return data[:, :, 0] if data.shape[2] == 1 else data


def _file_bits(name: str, path: str, options: BakeOptions):
    """How a map's files store it: heights as float, normal EXRs as half, colour 8-bit, the
    rest 16-bit (normals 8-bit with png8)."""
    if name == "height":
        return "float"
    if path.endswith(".exr"):
        return "half"
    if name == "color" or (name == "normal" and options.format is Format.PNG8):
        return 8
    return 16


def _write_preview(result: BakeResult, paths: dict[str, str], high: Mesh) -> None:
    """The compare sheet of the bake: high, low, low with its maps, heat map; and its statistics."""
    from .mips import linear_to_srgb
    from .preview.camera import orbit
    from .preview.render import Maps, RenderOptions, compare_sheet

    low = result.low
    cam = orbit(low.vertices[np.unique(low.faces)], 30.0, 20.0)
    maps = Maps(normal=result.normal, color=None if result.color is None else linear_to_srgb(result.color))
    sheet, stats = compare_sheet(high, low, maps, cam, RenderOptions(width=640, height=480, supersample=2))
    write_image(paths["preview"], sheet, bits=8, linear=False, dither=True)
    write_json(paths["preview_json"], stats)
    result.report["preview"] = stats


def _write_low(result: BakeResult, paths: dict[str, str], options: BakeOptions) -> None:
    """low.glb (TANGENT and the normal map embedded) and low.obj + low.mtl."""
    import tempfile

    from .export import save_glb, save_obj_with_material, split_for_tangents

    low = result.low
    png = None
    tangents = None
    mesh = low
    if result.normal is not None:
        mesh, tangents = split_for_tangents(low, result.tangent, result.sign)
        if options.format is not Format.EXR and options.convention is Convention.GL:
            with open(paths["normal"], "rb") as fh:
                png = fh.read()
        else:  # glTF wants an OpenGL-convention PNG: encode one for the GLB
            with tempfile.TemporaryDirectory(prefix="bakery-glb-") as tmp:
                p = os.path.join(tmp, "normal.png")
                write_image(p, encode_normal(result.normal, Convention.GL), bits=16, linear=True)
                with open(p, "rb") as fh:
                    png = fh.read()
    color_png = None
    if "color" in paths:
        with open(paths["color"], "rb") as fh:
            color_png = fh.read()
    save_glb(paths["low_glb"], mesh, tangents, png, color_png)
    save_obj_with_material(paths["low_obj"], mesh, os.path.basename(paths["normal"]) if "normal" in paths else None,
                           os.path.basename(paths["color"]) if "color" in paths else None)


def write_json(path: str, data: dict) -> None:
    """Write JSON atomically (NaN and Inf refused)."""
    from .mesh import _atomic_write

    _atomic_write(path, [(json.dumps(data, indent=2, allow_nan=False) + "\n").encode()])


def bake_files(high_path: str, low_path: str | None, outdir: str, options: BakeOptions, *,
               low_options: LowOptions | None = None, overwrite: bool = False,
               progress: Progress = _no_progress) -> dict:
    """The `bakery bake` job: load the meshes (making the low when none is given, UVs when the
    low has none), bake, write the maps, the low (when bakery made or changed it) and
    report.json. Returns the report. Nothing is written unless the whole job succeeded.
    """
    low_options = low_options or LowOptions()
    check_outputs(outdir, options, overwrite, with_low=low_path is None)  # fail before the slow part
    timer = _Timer()
    progress("load", 0, 2)
    with timer.stage("load"):
        if low_path is not None:
            # a missing low is reported before the (slow) high is read
            low = load_mesh(low_path, what="low mesh", texture=False)
        high = load_mesh(high_path, what="high mesh", texture=MapKind.COLOR in options.maps)
    progress("load", 2, 2)
    uv_report = None
    if low_path is None:
        low, uv_report = make_low(high, low_options, max(options.width, options.height), timer, progress)
    elif low.uv is None:
        from .uv import parameterize

        progress("parameterize", 0, 1)
        with timer.stage("parameterize"):
            low, _ = with_normals(low)
            low, pinfo = parameterize(low, _uv_options(low_options, max(options.width, options.height)))
        progress("parameterize", 1, 1)
        uv_report = {"parameterization": pinfo}
    paths = check_outputs(outdir, options, overwrite, with_low=uv_report is not None)
    result = bake_meshes(high, low, options, progress=progress, timer=timer)
    if uv_report is None and low_options.uv != "xatlas":
        result.report["warnings"].append(f"--uv {low_options.uv} ignored: the low has UVs and they are used as they are")
    if uv_report is not None:
        from .uv import uv_stats

        with timer.stage("parameterize"):
            uv_report.update(uv_stats(result.low, resolution=max(options.width, options.height)))
        if result.report.get("deviation"):
            uv_report["simplification_deviation"] = result.report["deviation"]
        result.report["uv"] = uv_report
        pinfo = uv_report.get("parameterization", {})
        if "fallback_from" in pinfo:
            result.report["warnings"].append(
                f"parameterize: xatlas failed ({pinfo['fallback_reason']}); charts made by {pinfo['method']} projection")
        if uv_report.get("overlapping_texels"):
            result.report["warnings"].append(f"{uv_report['overlapping_texels']} texels are covered by more than one triangle")
        result.report["settings"]["low"] = low_options.to_dict() if low_path is None else {"uv": low_options.uv}
    progress("write", 0, 1)
    write_result(result, paths, options, timer, high=high)
    progress("write", 1, 1)
    return result.report
