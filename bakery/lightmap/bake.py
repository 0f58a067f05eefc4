"""`bakery lightmap`: a scene's light map, in one atlas for the whole scene.

Load the scene (scene.py) -> its light-map UVs (the meshes' TEXCOORD_1, else one xatlas atlas
of the whole scene) -> the texels' points: a 4 x 4 grid over each texel, the points that lie
on its own triangle -> paths from every point (tracer.py), the texel's samples divided between
its points -> only the visible part of a texel (points inside a wall, or cut off from the
texel's centre by geometry, are left out) -> padding -> (denoise) -> lightmap.exr, scene.glb,
report.json, all or nothing.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from bakery.config import LightmapOptions
from bakery.errors import BakeryError, InputError, OptionError
from bakery.mesh import Mesh, face_normals
from bakery.stages import Progress, Timer, no_progress

_MOST_TEXELS = 16384  # a map's side, as --res allows

GRID = 4  # sample points per texel side
GATHER_NEAR = 3.0  # texels: a final-gather landing point nearer than this traces on (contact, corners)
INSIDE = 0.1  # a point whose first bounces leave through single-sided backs this often is inside


@dataclasses.dataclass
class LightmapResult:
    """E : (H, W, 3) float32 irradiance, padded; coverage, hit : (H, W) bool; mesh : the scene
    with its light-map UVs in uv1; albedo, normal : (H, W, 3) guide images; report : dict."""

    E: np.ndarray
    coverage: np.ndarray
    hit: np.ndarray
    mesh: Mesh
    albedo: np.ndarray
    normal: np.ndarray
    report: dict


def lightmap_uvs(mesh: Mesh, options: LightmapOptions, timer: Timer) -> tuple[Mesh, int, dict]:
    """The mesh with light-map UVs in uv1 (its TEXCOORD_1, else an xatlas atlas of the whole
    scene), the map's size, and what was done."""
    if mesh.uv1 is not None:
        res = options.res
        if res is None:
            raise InputError("the scene has its own light-map UVs (TEXCOORD_1): give --res N for the map's size")
        return mesh, res, {"source": "TEXCOORD_1"}
    from bakery.low.uv import UVOptions, charts_side, parameterize

    if options.res is None:  # the atlas is as large as its charts at --texels-per-unit
        side = charts_side(mesh, options.texels_per_unit)
        if not side <= _MOST_TEXELS:
            raise OptionError(f"--texels-per-unit {options.texels_per_unit:g}: the scene's charts would need a map of "
                              f"about {side:,.0f} texels a side, more than {_MOST_TEXELS:,}; give a lower density "
                              "or --res N")
    with timer.stage("atlas"):
        uv_opts = UVOptions(resolution=options.res or 0, padding=options.chart_padding,
                            texels_per_unit=options.texels_per_unit)
        made, info = parameterize(dataclasses.replace(mesh, uv=None, uv1=None, tangents=None), uv_opts)
    # the charts are the light-map UVs; the material UVs travel with the vertices xatlas split
    vmap = _vertex_map(mesh, made)
    out = dataclasses.replace(made, uv1=made.uv, uv=None if mesh.uv is None else mesh.uv[vmap],
                              colors=None if mesh.colors is None else mesh.colors[vmap])
    res = options.res or int(info["atlas_size"])
    if res > _MOST_TEXELS:
        raise OptionError(f"--texels-per-unit {options.texels_per_unit:g}: the scene's atlas is {res:,} texels a side, "
                          f"more than {_MOST_TEXELS:,}; give a lower density or --res N")
    return out, res, {"source": "xatlas", **{k: v for k, v in info.items() if k != "repack"}}


def _vertex_map(mesh: Mesh, made: Mesh) -> np.ndarray:
    """(V',) the original vertex of each of made's vertices (the same faces, same order)."""
    vmap = np.zeros(len(made.vertices), np.int64)
    vmap[made.faces.reshape(-1)] = mesh.faces.reshape(-1)
    return vmap


def _points(mesh: Mesh, uv_tri: np.ndarray, res: int):
    """The texels' sample points: (texel (n,), face (n,), barycentrics (n, 3), offset in the
    texel's grid (n,), coverage (res, res) bool, overlapping samples)."""
    from bakery.bake.texels import UVRaster

    raster = UVRaster(uv_tri, res, res, supersample=GRID, max_samples=1 << 22)
    texel, face, bary, cell, overlaps = [], [], [], [], 0
    for band in raster.bands:
        tile = raster.rasterize(*band)
        if not len(tile.run):
            continue
        texel.append(tile.texel)
        face.append(tile.face)
        bary.append(tile.bary)
        runs = tile.runs
        row = runs.row[tile.run] % GRID
        col = (runs.j0[tile.run] + tile.offset) % GRID
        cell.append(row * GRID + col)
        overlaps += tile.overlaps
    if not texel:
        raise BakeryError("the light-map UVs cover no texel of the map")
    texel, face, bary, cell = (np.concatenate(a) for a in (texel, face, bary, cell))
    coverage = np.zeros(res * res, bool)
    coverage[texel] = True
    return texel, face, bary, cell, coverage.reshape(res, res), overlaps


def bake_lightmap(scene, options: LightmapOptions, *, progress: Progress = no_progress,
                  timer: Timer | None = None) -> LightmapResult:
    """The light map of a loaded scene (scene.LightScene)."""
    from bakery.lightmap.tracer import TraceOptions, Tracer

    timer = timer or Timer()
    warnings: list[str] = []
    mesh, res, atlas = lightmap_uvs(scene.mesh, options, timer)
    scene = dataclasses.replace(scene, mesh=mesh)
    env = None
    if options.env:
        from bakery.preview.envmap import read_cube

        env = read_cube(options.env)
    if not (scene.lights or len(scene.emissive_faces) or options.sky is not None or env is not None):
        raise InputError(f"{scene.path}: the scene has no light, no emitter and no sky: nothing lights it (give "
                         "--sky R,G,B or --env DIR, or add KHR_lights_punctual lights or emissive materials)")
    with timer.stage("sample"):
        uv_tri = mesh.uv1[mesh.faces]
        texel, face, bary, cell, coverage, overlaps = _points(mesh, uv_tri, res)
        if overlaps and atlas["source"] == "TEXCOORD_1" and not options.allow_overlap:
            raise InputError(f"{scene.path}: the charts of TEXCOORD_1 overlap ({overlaps:,} samples covered twice): "
                             "each texel of a light map belongs to one surface (--allow-overlap bakes it anyway)")
        fn, _ = face_normals(mesh.vertices, mesh.faces)
        P = np.einsum("nk,nkj->nj", bary, mesh.vertices[mesh.faces[face]])
        N = np.einsum("nk,nkj->nj", bary, mesh.normals[mesh.faces[face]])
        N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
        G = fn[face] * np.where(np.einsum("ij,ij->i", fn[face], N) < 0, -1.0, 1.0)[:, None]
    trace = TraceOptions(bounces=options.bounces, roulette=options.roulette, sky=options.sky, env=env,
                         seed=options.seed)
    tracer = Tracer(scene, trace)
    gathered = options.gather and (options.bounces > 0 or options.roulette)
    try:
        with timer.stage("kernels"):
            tracer.load_kernels()
        if gathered:
            tracer.gather = _first_pass(tracer, trace, mesh, res, texel, cell, P, N, G, coverage, options, timer,
                                        progress)
        E, valid, noise = _trace(tracer, texel, cell, P, N, G, options, res, timer, progress)
    finally:
        tracer.close()
    hit = np.zeros(res * res, bool)
    hit[texel[valid]] = True
    hit = hit.reshape(res, res)
    # the texels' guides: albedo and normal at their first point (for the denoiser)
    albedo = np.zeros((res * res, 3), np.float32)
    normal = np.zeros((res * res, 3), np.float32)
    first = np.unique(texel, return_index=True)[1]
    albedo[texel[first]] = np.clip(tracer.surface.material("color", face[first], bary[first]), 0, 1)
    normal[texel[first]] = N[first]
    from bakery.bake.dilate import FillPlan

    with timer.stage("dilate"):
        plan = FillPlan(hit, radius=options.padding, must_fill=coverage & ~hit)
        Eimg = plan.apply(E.reshape(res, res, 3).astype(np.float32), np.zeros(3))
        albedo = plan.apply(albedo.reshape(res, res, 3), np.zeros(3))
        normal = plan.apply(normal.reshape(res, res, 3), np.zeros(3))
    if options.denoise:
        from bakery.lightmap.denoise import denoise

        with timer.stage("denoise"):
            Eimg = denoise(Eimg, albedo, normal, coverage, padding=options.padding)
    missed = int((coverage & ~hit).sum())
    if missed:
        warnings.append(f"{missed:,} texels lie wholly inside geometry (under a wall, in an intersecting mesh) and "
                        "were filled from their neighbours")
    report = {
        "settings": options.to_dict() | {"res": res},
        "atlas": atlas,
        "counts": {"texels": int(coverage.sum()), "points": int(len(texel)), "points_inside": int((~valid).sum()),
                   "texels_inside": missed, "paths": int(noise["paths"]), "rays": int(tracer.rays),
                   "path_shadow_rays": int(tracer.path_rays[0]), "path_bounce_rays": int(tracer.path_rays[1]),
                   "triangles": int(mesh.n_faces), "lights": len(scene.lights),
                   "emissive_triangles": int(len(scene.emissive_faces))},
        "noise": {"relative_std_error_mean": noise["relative"], "meaning": "the mean over texels of the standard "
                  "error of the texel's estimate over its luminance"},
        "irradiance": {"min": float(Eimg[coverage].min()), "max": float(Eimg[coverage].max()),
                       "units": "the lights' intensity per mesh unit squared (I cos / s^2)"},
        "rays_per_second": float(tracer.path_rays.sum() / max(timer.t.get("trace", 0.0), 1e-9)),  # the paths'
        "timings": dict(timer.t),
        "warnings": warnings,
    }
    return LightmapResult(Eimg, coverage, hit, mesh, albedo, normal, report)


def _first_pass(tracer, trace, mesh, res, texel, cell, P, N, G, coverage, options, timer, progress):
    """The final gather's first pass: the light map at a quarter of the samples, with one bounce
    less when the bounces are counted (the gather adds it), padded over the charts' edges.
    Returns Tracer.gather: (map (res, res, 3) float32, its whole texels (res, res) uint8,
    light-map UVs (F, 3, 2), the distance per face within which a landing point is too near to
    read the map (GATHER_NEAR texels))."""
    from bakery.bake.dilate import FillPlan

    first = dataclasses.replace(trace, bounces=trace.bounces if trace.roulette else trace.bounces - 1)
    tracer.options = first
    try:
        E1, valid1, _ = _trace(tracer, texel, cell, P, N, G, options, res, timer, progress,
                               samples=max(1, options.samples // 4), stage="pass 1/2")
    finally:
        tracer.options = trace
    hit1 = np.zeros(res * res, bool)
    hit1[texel[valid1]] = True
    hit1 = hit1.reshape(res, res)
    plan = FillPlan(hit1, radius=max(options.padding, 2), must_fill=coverage & ~hit1)
    E1 = plan.apply(E1.reshape(res, res, 3).astype(np.float32), np.zeros(3))
    # a texel some of whose points are inside something or cut off holds one side of what it
    # covers (a wall's lit side over the floor it shares with the dark room): never read
    whole = np.bincount(texel, weights=~valid1, minlength=res * res).reshape(res, res) == 0
    whole &= hit1 | ~coverage
    luv = mesh.uv1[mesh.faces].astype(np.float64)
    e1, e2 = luv[:, 1] - luv[:, 0], luv[:, 2] - luv[:, 0]
    uv_area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) * res * res  # texels
    texel_size = np.sqrt(tracer.area / np.maximum(uv_area, 1e-300))  # the tracer's own face areas
    near = np.where(uv_area > 0, GATHER_NEAR * texel_size, np.inf)
    return E1, whole.astype(np.uint8), luv, near


def _trace(tracer, texel, cell, P, N, G, options, res, timer, progress, *, samples=None, stage="light"):
    """Paths from every point; per texel the mean over its visible points' paths."""
    S = samples or options.samples
    count = np.bincount(texel, minlength=res * res)
    per_point = np.maximum(1, -(-S // np.maximum(count[texel], 1)))  # paths of each point
    n_pts = len(texel)
    # the points ordered by texel; each point's paths are numbered within its texel
    order = np.argsort(texel, kind="stable")
    texel, cell, P, N, G, per_point = texel[order], cell[order], P[order], N[order], G[order], per_point[order]
    csum = np.cumsum(per_point)
    first_of = np.searchsorted(texel, texel)  # the texel's first point
    start_in_texel = (csum - per_point) - (csum - per_point)[first_of]
    E_sum = np.zeros((n_pts, 3))
    E_sq = np.zeros(n_pts)
    inside_n = np.zeros(n_pts)
    budget = 1 << 20  # paths at a time (a call's last tasks leave a thread idle: not too many calls)
    t0 = time.perf_counter()
    total = int(per_point.sum())
    done = 0
    progress(stage, 0, total)
    lo = 0
    lum = np.array([0.2126, 0.7152, 0.0722])
    while lo < n_pts:
        hi = int(np.searchsorted(csum, (csum[lo - 1] if lo else 0) + budget, side="right"))
        hi = max(hi, lo + 1)
        sl = slice(lo, hi)
        E_sum[sl], E_sq[sl], inside_n[sl] = tracer.paths(P[sl], N[sl], G[sl], texel[sl].astype(np.int64),
                                                         start_in_texel[sl], per_point[sl])
        done += int(per_point[sl].sum())
        progress(stage, done, total)
        lo = hi
    timer.add("trace", time.perf_counter() - t0)
    valid = inside_n / per_point <= INSIDE
    # the visible part of a texel: its points that its centre's point sees (a thin wall through the
    # texel, or another surface's edge, cuts the rest off)
    with timer.stage("visibility"):
        valid = _visible_part(tracer, texel, cell, P, G, valid)
    w = np.where(valid, per_point, 0).astype(np.float64)
    n_t = np.bincount(texel, weights=w, minlength=res * res)
    E_t = np.stack([np.bincount(texel, weights=np.where(valid, E_sum[:, k], 0.0), minlength=res * res)
                    for k in range(3)], axis=1)
    sq_t = np.bincount(texel, weights=np.where(valid, E_sq, 0.0), minlength=res * res)
    got = n_t > 0
    E_t[got] /= n_t[got, None]
    # the standard error of each texel's mean luminance, relative to it
    mean_l = E_t @ lum
    var = np.where(got, sq_t / np.maximum(n_t, 1) - mean_l ** 2, 0.0)
    rel = np.sqrt(np.maximum(var, 0.0) / np.maximum(n_t, 1)) / np.maximum(mean_l, 1e-12)
    sel = got & (mean_l > 1e-9)
    noise = {"paths": float(per_point.sum()), "relative": float(rel[sel].mean()) if sel.any() else 0.0}
    # back in the points' original order for the caller
    inv = np.empty(n_pts, np.int64)
    inv[order] = np.arange(n_pts)
    return E_t, valid[inv], noise


def _visible_part(tracer, texel, cell, P, G, valid):
    """valid (n,) without the points the texel's reference point (its valid point nearest the
    texel's centre) does not see."""
    centre = np.array([(GRID - 1) / 2.0, (GRID - 1) / 2.0])
    rc = np.stack([cell // GRID, cell % GRID], axis=1).astype(np.float64)
    d2 = ((rc - centre) ** 2).sum(axis=1)
    key = np.where(valid, d2, np.inf)
    # the reference of each texel: its valid point of least distance to the centre
    order = np.lexsort((key, texel))
    starts = np.flatnonzero(np.r_[True, texel[order][1:] != texel[order][:-1]])
    ref = np.empty(len(texel), np.int64)
    ref[order] = np.repeat(order[starts], np.diff(np.r_[starts, len(order)]))
    test = np.flatnonzero(valid & (ref != np.arange(len(texel))) & valid[ref])
    if not len(test):
        return valid
    a = P[ref[test]] + 1e-4 * tracer.caster.scale * G[ref[test]]
    b = P[test] + 1e-4 * tracer.caster.scale * G[test]
    v = b - a
    dist = np.linalg.norm(v, axis=1)
    ok = dist > 0
    to = np.zeros_like(v)
    to[ok] = v[ok] / dist[ok, None]
    seen = np.ones(len(test), bool)
    seen[ok] = tracer.visible(a[ok], to[ok], dist[ok])
    out = valid.copy()
    out[test[~seen]] = False
    return out
