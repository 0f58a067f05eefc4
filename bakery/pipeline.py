"""Plan and run a bake: load -> (make the low) -> tangents -> bake loop (sample -> raycast ->
encode, per band: tiles.py) -> dilate -> write (outputs.py).

Only the stages the requested maps need are run: a height-only bake computes no tangents.
The library never prints; it logs and reports progress through a callback
``progress(stage, done, total)``.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import time

import numpy as np

from bakery import __version__
from bakery.bake.dilate import FillPlan
from bakery.bake.maps import channels_for
from bakery.bake.normals import high_normals
from bakery.bake.parts import match_parts
from bakery.bake.rays import RayCaster, SceneSet
from bakery.bake.raysource import deviation as measure_deviation
from bakery.bake.raysource import make_ray_source, pushed_cage
from bakery.bake.raysource import reach as measure_reach
from bakery.bake.result import BakeResult
from bakery.bake.sampling import sample_bilinear
from bakery.bake.tangents import mesh_tangents
from bakery.bake.texels import UVRaster
from bakery.bake.texels import interpolate as _interp
from bakery.bake.tiles import TileContext, run_tiles
from bakery.config import BakeOptions, LowOptions, MapKind, Match, RayNormals
from bakery.conventions import describe as describe_conventions
from bakery.conventions import resolve_distance
from bakery.errors import BakeryError, InputError
from bakery.io.outputs import check_outputs, write_result
from bakery.low.lowgen import make_low, unwrap_low
from bakery.mesh import Mesh, face_normals, load_mesh, validate, with_normals, zero_area_faces
from bakery.stages import Progress, Timer, no_progress

log = logging.getLogger(__name__)


def bake_meshes(high: Mesh, low: Mesh, options: BakeOptions, *, cage: Mesh | None = None,
                progress: Progress = no_progress, timer: Timer | None = None) -> BakeResult:
    """Bake maps of `high` onto `low` (which must have UVs). Pure: no files touched.

    cage : the low with its vertices moved (the same faces, corners and order): rays start at the
    cage point of each sample and run towards and past the low point (see raysource.py).
    """
    timer = timer or Timer()
    warnings: list[str] = []
    scale = options.curvature_scale
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise BakeryError(f"--curvature-scale is the mean curvature |H| curvature.png shows white, in 1/mesh units: "
                          f"a number above 0, got {scale:g}")
    validate(high, what="high mesh")
    validate(low, need_uv=True, what="low mesh")
    if cage is not None:
        validate(cage, what="cage mesh")
        if options.front is not None:
            warnings.append("--front ignored: with a cage, rays start at the cage")
        if options.ray_normals is RayNormals.LOW:
            warnings.append("--ray-normals ignored: with a cage, rays run from the cage towards the low")
    channels = channels_for(options)
    want_normal = any(c.needs_tangents for c in channels)
    H, W, K = options.height, options.width, options.supersample

    # preparing the meshes (normals, degenerate faces) is part of loading them
    with timer.stage("load"):
        if low.normals is None:
            warnings.append(
                "low mesh has no normals: the maps are baked for angle-weighted smooth normals, written with the low "
                "to low.glb and low.obj; shade the low with those normals (or export it with its own)"
            )
        low, bad_low_n = with_normals(low)
        high, bad_high_n, high_warnings = high_normals(high, options.high_normals, options.high_smooth_angle)
        warnings += high_warnings
        if bad_low_n or bad_high_n:
            warnings.append(f"{bad_low_n + bad_high_n} zero-length vertex normals replaced")
        if low.n_faces > high.n_faces:
            warnings.append(f"the low has more triangles ({low.n_faces:,}) than the high ({high.n_faces:,}): are "
                            "HIGH and --low the wrong way round? (bake HIGH --low LOW)")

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
        if cage is not None:
            counts["cage_inward_samples"] = 0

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
        matching = match_parts(low, high, options.match)
        source = make_ray_source(low, options.ray_normals, cage, part=low.part)
        if source.open_vertices:
            warnings.append(f"the cage is open at {source.open_vertices} vertices of the low (its corners there are "
                            "apart): the rays of the faces meeting there part too")
        if matching.mode is Match.NAME:
            if matching.unmatched:
                warnings.append("low parts matching no high part, baked against the whole high: "
                                + ", ".join(repr(n) if n else "(unnamed faces)" for n in matching.unmatched))
            if matching.unclaimed:
                warnings.append("high parts no low part matches, baked onto nothing: "
                                + ", ".join(repr(n) for n in matching.unclaimed))
    progress("bvh", 0, 1)
    t_bvh = time.perf_counter()
    groups = list(matching.high_faces) if matching.mode is Match.NAME else None
    scenes = SceneSet(high.vertices, high.faces, groups, threads=options.threads)
    bvh_s = time.perf_counter() - t_bvh
    timer.add("raycast", bvh_s)  # the BVH build is part of the ray stage
    progress("bvh", 1, 1)
    with timer.stage("raycast"):
        front, rear, deviation = _search_distances(high, low, options, source, scenes, matching, diag,
                                                   cage is not None)
    want_color = MapKind.COLOR in options.maps
    color_fn = _color_source(high, options) if want_color else None
    surface = _surface(high, options, channels, timer)
    light = None
    if any(c.occlusion for c in channels):
        progress("occluders", 0, 1)
        with timer.stage("occlusion"):
            light = _light_setup(high, low, options, scenes, diag)
        progress("occluders", 1, 1)
        counts["ao_rays"] = counts["shadow_rays"] = 0
    with timer.stage("sample"):
        # per-corner attributes gathered once: low P | N (| the ray source's X) (| T | sign)
        low_parts = [low.vertices[low.faces], low.normals[low.faces]]
        if source.corners is not None:
            low_parts.append(source.corners)
        if want_normal:
            low_parts += [tangent, sign[:, :, None]]
        low_corners = np.ascontiguousarray(np.concatenate(low_parts, axis=2))
    level_args = dict(low=low, low_corners=low_corners, high=high, scenes=scenes, source=source, group=matching.group,
                      front=front, rear=rear, channels=channels, color_fn=color_fn, light=light, options=options,
                      timer=timer, surface=surface)
    from bakery.bake.udim import tiles as udim_tiles

    tiles = udim_tiles(low.uv[low.faces], options.udim)
    if tiles[0].number is None:
        from bakery.bake.udim import overshoot

        over = overshoot(low.uv[low.faces])
        if over:
            warnings.append(f"{over:,} low triangles reach past the 0..1 UV square: their parts outside it are not "
                            "in the maps")
    baked = []  # per tile: [Tile, images, coverage, hit, rebaked]
    overlaps = []
    short = None
    try:
        for tile in tiles:
            images, coverage, hit_mask, overlap = _bake_level(H, W, K, counts, progress=progress, tile=tile,
                                                              **level_args)
            if not coverage.any() and tile.number is None:
                raise BakeryError("the low mesh's UVs cover no texel of the map (are its UVs inside 0..1?)")
            overlaps.append(overlap)
            rebaked = None
            if options.mips and options.mip_mode == "rebake":
                from bakery.bake.mips import level_sizes

                rebaked = []
                for lvl, (h, w) in enumerate(level_sizes(H, W)[1:], start=1):
                    # supersampling that covers the level's texel footprint in level-0 samples:
                    # every level costs about what level 0 did
                    k_l = K * (1 << lvl)
                    sub = dict.fromkeys(counts, 0)
                    with timer.stage("rebake"):
                        m, cov_l, hit_l, _ = _bake_level(h, w, k_l, sub, progress=no_progress, tile=tile,
                                                         **level_args)
                        rebaked.append((_dilate(m, cov_l, hit_l, options.padding, channels), cov_l))
            baked.append([tile, images, coverage, hit_mask, rebaked])
        # the tiles' texels stacked (a blank row between tiles, so no chart runs into the next)
        images, coverage, hit_mask = _stacked(baked)
        if not coverage.any():
            raise BakeryError("the low mesh's UVs cover no texel of the map")
        short, severe = _short_reach(coverage, hit_mask, high, low, source, scenes, matching, front, rear,
                                     cage is not None)
        if short is not None:
            if severe and (options.strict or not hit_mask.any()):
                raise BakeryError(short)
            warnings.append(short)
    finally:
        scenes.close()
        if light is not None:
            light.close()
    overlap_faces = np.unique(np.concatenate(overlaps))

    counts["texels"] = int(coverage.sum())
    counts["miss_texels"] = int((coverage & ~hit_mask).sum())
    if counts["miss_texels"] and short is None:  # (else the line on the distances said it)
        warnings.append(f"{counts['miss_texels']} texels inside charts had no hit and were filled from neighbours")
    if counts["uv_overlap_samples"]:
        warnings.append(_overlap_warning(counts["uv_overlap_samples"], overlap_faces, low,
                                         MapKind.MISSES in options.maps))
    if cage is not None:
        counts["cage_open_vertices"] = source.open_vertices
        if counts["cage_inward_samples"]:
            warnings.append(f"{counts['cage_inward_samples']} samples have their cage point inside the low: their rays "
                            "start inside and run outward")

    # (NaN and Inf propagate through min and max: two reductions tell a finite image, and only a
    # map that is not one is counted texel by texel)
    bad = {name: int((~np.isfinite(img)).any(axis=-1).sum() if img.ndim == 3 else (~np.isfinite(img)).sum())
           for name, img in images.items() if not (np.isfinite(img.min()) and np.isfinite(img.max()))}
    bad = {name: n for name, n in bad.items() if n}
    if bad:  # checked before any file is written: a bake writes all of its files or none
        raise BakeryError("the bake does not fit in float32 (NaN or Inf at " + ", ".join(
            f"{n} texels of the {name} map" for name, n in bad.items()) + "): are the lights too bright or too close?")
    hvals = images["height"][hit_mask]
    height_stats = {"min": float(hvals.min()), "max": float(hvals.max()), "units": "mesh"}
    extra = _map_records(images, hit_mask, high, options, surface)

    progress("dilate", 0, 1)
    with timer.stage("dilate"):
        for entry in baked:
            entry[1] = _dilate(entry[1], entry[2], entry[3], options.padding, channels)
    progress("dilate", 1, 1)
    del images  # (the stacked copy: the tiles' own images are written)
    first = baked[0]

    cast_s = timer.t["raycast"] - bvh_s
    report = {
        "settings": options.to_dict() | {"front_units": "cage" if cage is not None else _per_part(front, matching),
                                         "rear_units": _per_part(rear, matching), "high_diagonal": diag,
                                         "cage": None if cage is None else cage.name}
        | ({"ao_distance_units": light.distance} if light is not None else {}),
        "conventions": describe_conventions(options.convention),
        "parts": matching.report(),
        "rays": {"source": source.kind, "split_corners": source.split_corners, "bvh_build_s": bvh_s, "cast_s": cast_s,
                 "per_second": counts["rays"] / cast_s if cast_s > 0 else 0.0},
        "deviation": deviation,
        "timings": dict(timer.t),
        "counts": counts,
        "height": height_stats,
        "warnings": warnings,
    } | extra
    if tiles[0].number is not None:
        report["udim"] = {"tiles": [t.number for t in tiles],
                          "texels": {str(e[0].number): int(e[2].sum()) for e in baked}}
    if MapKind.BUMP in options.maps:
        lo, hi = height_stats["min"], height_stats["max"]
        scale = hi - lo if hi > lo else 1.0
        report["bump"] = {"offset": lo, "scale": scale, "meaning": "height = offset + scale * bump"}
    cage_used = None
    if options.write_cage:
        cage_used = source.corners if cage is not None else pushed_cage(
            low, source, front[matching.group] if np.ndim(front) else front)
    return BakeResult(images=first[1], coverage=first[2], hit=first[3], report=report, low=low, tangent=tangent,
                      sign=sign, rebaked=first[4], cage=cage_used,
                      tiles=[(e[0].number, e[1], e[2], e[3], e[4]) for e in baked])


def _map_records(images: dict, hit: np.ndarray, high: Mesh, options: BakeOptions, surface) -> dict:
    """What the report says of the maps whose files need it: curvature's range and the scale of
    its painter's map, position's box, the ID table."""
    out = {}
    if "curvature" in images:
        from bakery.bake.curvature import painter_scale

        h = images["curvature"][hit]
        out["curvature"] = {"units": "1/mesh", "min": float(h.min()), "max": float(h.max()),
                            "scale": float(options.curvature_scale or painter_scale(h)),
                            "scale_from": "--curvature-scale" if options.curvature_scale else "p99 of |H|"}
    if "position" in images:
        lo, hi = high.bounds()
        out["position"] = {"units": "mesh", "box": [[float(x) for x in lo], [float(x) for x in hi]]}
    if "id" in images:
        out["id"] = surface.ids.report()
    return out


def _overlap_warning(samples: int, faces: np.ndarray, low: Mesh, marked: bool) -> str:
    """Where the low's UVs overlap: the samples, the triangles (the first few by index) and
    their UV box, and where the misses map shows them."""
    uv = low.uv[low.faces[faces]].reshape(-1, 2) if len(faces) else np.zeros((1, 2))
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    shown = ", ".join(str(int(f)) for f in faces[:5]) + (", ..." if len(faces) > 5 else "")
    return (f"{samples} samples are covered by overlapping UV triangles ({len(faces)} low triangles: {shown}; "
            f"UV box u {lo[0]:.4g}..{hi[0]:.4g}, v {lo[1]:.4g}..{hi[1]:.4g}); each takes the lowest-numbered "
            "triangle: " + ("yellow in misses.png" if marked else "--maps misses marks them yellow"))


def _search_distances(high, low, options, source, scenes, matching, diag, caged):
    """How far rays search outward (front) and inward (rear), mesh units: as given (relative ones
    to the high's diagonal), else measured: 1.5 times the largest low-to-high distance along the
    bake's rays at random points of the low (searching up to 10% of the diagonal), at least 0.1%
    of it, 10% where some points found nothing. With matched parts, each low part measures its
    own against its own high parts (relative to their diagonal, as if baked alone): front and
    rear are then (G,) arrays. Returns (front, rear, deviation report or None)."""
    # a cage's rays start at the cage: only rear may need measuring
    measured = (options.front is None and not caged) or options.rear is None
    auto, deviation = None, None
    if measured:
        if matching.group is None:
            deviation = measure_deviation(low, source, scenes.closest_hits, search=0.1 * diag)
            auto = _auto_distance(deviation, diag)
        else:
            per, auto = [], []
            for g in range(matching.groups):
                faces = np.flatnonzero(matching.group == g)
                d_g = high.diagonal(matching.high_faces[g])
                dev = measure_deviation(low, source, _group_cast(scenes, g), search=0.1 * d_g, faces=faces)
                per.append(dev | {"low": matching.names[g]})
                auto.append(_auto_distance(dev, d_g))
            auto = np.asarray(auto)
            n = np.array([d["samples"] for d in per], dtype=np.float64)
            w = n / n.sum() if n.sum() > 0 else np.full(len(n), 1.0 / len(n))
            # over all parts: the sample-weighted mean, the largest part p99 and max
            deviation = {"mean": float(np.dot(w, [d["mean"] for d in per])), "p99": float(max(d["p99"] for d in per)),
                         "max": float(max(d["max"] for d in per)),
                         "miss_fraction": float(np.dot(w, [d["miss_fraction"] for d in per])),
                         "samples": int(n.sum()), "parts": per}
    # with a cage, each ray's front is its own distance to the cage (`front` only sizes a written cage)
    front = resolve_distance(options.front, diag) if options.front is not None else auto if not caged else 0.0
    rear = resolve_distance(options.rear, diag) if options.rear is not None else auto
    return front, rear, deviation


def _group_cast(scenes, g: int):
    """(origins, dirs, front, rear) -> Hits against part group g's scene alone."""
    return lambda o, d, f, r: scenes.closest_hits(o, d, f, r, group=np.full(len(o), g))


# misses above this fraction of the chart texels are named with the distances that reach them:
# scattered misses (a grazing texel, a chart's rim) are filled from their neighbours unseen, but
# one in a hundred is a patch a texture artist sees
MISS_WARN_FRACTION = 0.01


def _short_reach(coverage, hit, high, low, source, scenes, matching, front, rear, caged):
    """One line when the rays fall short: most texels of a chart (a connected patch of covered
    texels) found no surface (severe: an error with --strict), or more than MISS_WARN_FRACTION
    of all chart texels did: how many, the distances searched, and the distances that reach the
    high (1.5 times the farthest hit each way along the bake's rays at random points of the low,
    searching as far as the high and low span). Returns (line or None, severe)."""
    if hit.all() or not (coverage & ~hit).any():
        return None, False  # nothing missed (and no scipy import on the fast path)
    from scipy import ndimage

    labels, n = ndimage.label(coverage, structure=np.ones((3, 3), bool))
    size = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    missed = np.bincount(labels.ravel(), weights=(coverage & ~hit).ravel(), minlength=n + 1)[1:]
    frac = missed / np.maximum(size, 1)
    bad = frac > 0.5
    texels, n_missed = int(coverage.sum()), int(missed.sum())
    if not bad.any() and n_missed <= MISS_WARN_FRACTION * texels:
        return None, False
    worst = int(np.argmax(np.where(bad, frac, -1.0)))
    searched = (f"from the cage, rear {np.max(rear):g}" if caged
                else f"front {np.max(front):g} / rear {np.max(rear):g}")
    if not hit.any():
        line = f"no ray hit the high mesh ({texels:,} texels, searching {searched} mesh units)"
    elif bad.any():
        line = (f"{int(bad.sum())} of {n} charts mostly found no surface (worst {frac[worst]:.0%} of its "
                f"{int(size[worst]):,} texels; {n_missed:,} texels missed in all) searching {searched} mesh units")
    else:
        line = (f"{n_missed:,} of {texels:,} chart texels ({n_missed / texels:.1%}) found no surface searching "
                f"{searched} mesh units and were filled from neighbours")
    span = np.concatenate([high.bounds(), low.bounds()])
    search = float(np.linalg.norm(span.max(axis=0) - span.min(axis=0)))
    outward, inward = [], []
    for g in range(matching.groups if matching.group is not None else 1):
        faces = None if matching.group is None else np.flatnonzero(matching.group == g)
        cast = scenes.closest_hits if matching.group is None else _group_cast(scenes, g)
        out, inn = measure_reach(low, source, cast, search=search, faces=faces)
        outward += [] if out is None else [out]
        inward += [] if inn is None else [inn]
    severe = bool(bad.any())
    if not outward and not inward:
        return line + f": nothing within {search:g} of the low along its rays (are HIGH and LOW aligned?)", severe
    floor = 1e-3 * high.diagonal()
    suggest = []
    if not caged:
        suggest.append(f"--front {max(1.5 * max(outward, default=0.0), float(np.max(front)), floor):.4g}")
    suggest.append(f"--rear {max(1.5 * max(inward, default=0.0), float(np.max(rear)), floor):.4g}")
    return line + ": " + " ".join(suggest) + (" reach it" if severe or not hit.any() else " reach the high"), severe


def _per_part(distance, matching):
    """A search distance for the report: one number, or {low part: number} when measured per part."""
    if not np.ndim(distance):
        return float(distance)
    return {name: float(d) for name, d in zip(matching.names, distance)}


def _auto_distance(deviation: dict, diag: float) -> float:
    """1.5 times the measured deviation, at least 0.1% of the diagonal; 10% where points missed."""
    auto = max(1.5 * deviation["max"], 1e-3 * diag)
    if deviation["miss_fraction"] > 0:
        auto = max(auto, 0.1 * diag)  # parts of the low are farther: search as far as measured
    return auto


@dataclasses.dataclass(frozen=True)
class LightSetup:
    """What the AO, light and thickness samplers cast against: occluders (rays.RayCaster of the
    whole high, and the low with ao_include_low), high (of the whole high: thickness), rays per
    sample, distance (mesh units), seed, lights ((kind, (x, y, z), intensity), ...); owned:
    the casters built for these maps alone (closed after the bake); thickness_rays: the
    thickness map's rays per texel."""

    occluders: object
    high: object
    rays: int
    distance: float
    seed: int
    lights: tuple
    owned: tuple
    thickness_rays: int = 0
    tracer: object = None  # lightmap.tracer.Tracer of the high, for a light map with bounces

    def close(self) -> None:
        for caster in self.owned:
            caster.close()
        if self.tracer is not None:
            self.tracer.close()


def _light_setup(high: Mesh, low: Mesh, options: BakeOptions, scenes, diag: float) -> LightSetup:
    """The occluders of the light maps: the whole high (every part, as Substance's 'Always'), and
    the low too with ao_include_low; the bake's own scene when that is what it already is."""
    distance = resolve_distance(options.ao_distance, diag) if options.ao_distance is not None else 0.1 * diag
    owned = []
    if len(scenes.scenes) == 1 and scenes.face_maps[0] is None:
        whole = scenes.scenes[0]
    else:
        whole = RayCaster(high.vertices, high.faces, threads=options.threads)
        owned.append(whole)
    occluders = whole
    if options.ao_include_low:
        v = np.concatenate([high.vertices, low.vertices])
        occluders = RayCaster(v, np.concatenate([high.faces, low.faces + len(high.vertices)]), threads=options.threads)
        owned.append(occluders)
    lights = tuple(("point", tuple(p[:3]), float(p[3])) for p in options.lights) + tuple(
        ("directional", tuple(d[:3]), float(d[3])) for d in options.light_dirs)
    tracer = _light_tracer(high, lights, options) if options.bounces and MapKind.LIGHT in options.maps else None
    return LightSetup(occluders, whole, options.ao_rays, distance, options.seed, lights, tuple(owned),
                      options.thickness_rays_resolved, tracer)


def _light_tracer(high: Mesh, lights: tuple, options: BakeOptions):
    """The light map's path tracer (bakery lightmap's) on the high: its materials' base colour
    the albedo (0.8 without materials), the bake's lights."""
    from bakery.io.materials import Material
    from bakery.lightmap.scene import Light, LightScene
    from bakery.lightmap.tracer import TraceOptions, Tracer

    mesh = high
    if mesh.material is None or not mesh.materials:
        mesh = dataclasses.replace(high, material=np.zeros(high.n_faces, np.int64),
                                   materials=(Material(name="default", base_color=(0.8, 0.8, 0.8, 1.0)),))
    scene_lights = []
    for kind, where, intensity in lights:
        w = np.asarray(where, np.float64)
        if kind == "point":
            scene_lights.append(Light("point", tuple(w), (0.0, 0.0, -1.0), (1.0, 1.0, 1.0), intensity))
        else:  # towards the light -> the way it shines
            scene_lights.append(Light("directional", (0.0, 0.0, 0.0), tuple(-w / np.linalg.norm(w)), (1.0, 1.0, 1.0),
                                      intensity))
    return Tracer(LightScene(mesh=mesh, lights=scene_lights, path=high.name or "high"),
                  TraceOptions(bounces=options.bounces, roulette=True, seed=options.seed), threads=options.threads)


def _stacked(baked: list):
    """The images, coverage and hit of every tile one under another, a blank row between two:
    what the report's figures and the reach check see as one map."""
    if len(baked) == 1:
        return baked[0][1], baked[0][2], baked[0][3]
    def gap(a):
        return np.zeros((1,) + a.shape[1:], a.dtype)
    rows = lambda arrays: np.concatenate([x for a in arrays for x in (a, gap(a))][:-1])  # noqa: E731
    images = {name: rows([e[1][name] for e in baked]) for name in baked[0][1]}
    return images, rows([e[2] for e in baked]), rows([e[3] for e in baked])


def _bake_level(H, W, K, counts, *, low, low_corners, high, scenes, source, group, front, rear, channels, color_fn,
                light, options, timer, progress, surface=None, tile=None):
    """Cast and accumulate one map size (of one UDIM tile: its triangles, their UVs moved into
    0..1): (channel images, coverage (H, W), hit (H, W), overlapping low triangles)."""
    flat = {c.name: np.zeros((H * W, c.width), np.float32) for c in channels}
    coverage = np.zeros(H * W, bool)
    hit_mask = np.zeros(H * W, bool)
    with timer.stage("sample"):
        uv_tri = low.uv[low.faces]
        if tile is not None and tile.number is not None:
            uv_tri = uv_tri - np.asarray(tile.offset)
        raster = UVRaster(uv_tri, H, W, supersample=K, max_samples=options.tile_samples,
                          usable=None if tile is None else tile.faces)
    ctx = TileContext(low_corners, high.faces, np.ascontiguousarray(high.normals.T), high.vertices, scenes, source,
                      front, rear, channels, flat, coverage, hit_mask, W, K, color_fn, group, light,
                      surface=surface)
    run_tiles(raster, ctx, options.threads, counts, timer, progress)
    images = {name: img.reshape(H, W) if img.shape[1] == 1 else img.reshape(H, W, -1) for name, img in flat.items()}
    overlap = np.unique(np.concatenate(ctx.overlap_faces)) if ctx.overlap_faces else np.zeros(0, np.int64)
    return images, coverage.reshape(H, W), hit_mask.reshape(H, W), overlap


def _dilate(images: dict, coverage: np.ndarray, hit: np.ndarray, padding: int, channels) -> dict:
    """Pad the padded channels outward from the texels that were hit; misses inside charts are
    filled too. The others are kept as they are."""
    plan = FillPlan(hit, radius=padding, must_fill=coverage & ~hit)  # one distance transform for all maps
    out = {}
    for ch in channels:
        img = images[ch.name]
        if not ch.padded:
            out[ch.name] = img
            continue
        arr = img if img.ndim == 3 else img[:, :, None]
        filled = plan.apply(arr, np.asarray(ch.empty))
        out[ch.name] = filled if img.ndim == 3 else filled[:, :, 0]
    return out


def _surface(high: Mesh, options: BakeOptions, channels, timer: Timer):
    """What the requested maps read of the high beyond its shape (surface.Surface), or None
    (timed as the 'surface' stage when there is any)."""
    from bakery.bake.surface import Surface, high_detail, id_table

    names = {c.name for c in channels}
    material_maps = names & {"roughness", "metallic", "emissive"}
    if material_maps and high.material is None:
        raise InputError(f"{high.name}: --maps {','.join(sorted(material_maps))} transfers the high's materials, "
                         "and it has none (glTF materials, OBJ usemtl with an MTL)")
    wants_detail = options.high_normal_maps and names & {"normal", "object_normal"}
    if not (material_maps or wants_detail or names & {"curvature", "id"}):
        return None
    t0 = time.perf_counter()
    detail = high_detail(high) if wants_detail else None
    curvature = None
    if "curvature" in names:
        from bakery.bake.curvature import mean_curvature

        curvature = mean_curvature(high.vertices, high.faces, high.normals)
    ids = id_table(high, options.id_source) if "id" in names else None
    if not (material_maps or detail is not None or curvature is not None or ids is not None):
        return None
    timer.add("surface", time.perf_counter() - t0)
    return Surface(high, curvature=curvature, ids=ids, detail=detail)


def _color_source(high: Mesh, options: BakeOptions):
    """A function (face (n,), bary (n, 3), point (n, 3)) -> linear RGB (n, 3) for the colour map."""
    from bakery.config import ColorSource
    from bakery.scenes import procedural

    src = options.color_source
    textured = high.uv is not None and (high.texture is not None
                                        or any("base_color" in m.textures for m in high.materials))
    if src is ColorSource.AUTO:
        src = ColorSource.TEXTURE if textured else ColorSource.VERTEX if high.colors is not None else (
            ColorSource.TEXTURE if high.material is not None else None)  # materials' base colour factors
        if src is None:
            raise InputError(f"{high.name}: --maps color needs a base-colour texture with UVs, vertex colours, "
                             "or a procedural --color-source")
    if src is ColorSource.TEXTURE and high.material is not None:
        from bakery.bake.surface import Surface

        surface = Surface(high)  # each face's material: its base colour factor times its texture
        return lambda f, b, p: surface.material("color", f, b)
    if src is ColorSource.TEXTURE:
        if high.texture is None or high.uv is None:
            raise InputError(f"{high.name}: has no base-colour texture with UVs for --color-source texture")
        from bakery.bake.mips import srgb_to_linear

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


def bake_files(high_path: str, low_path: str | None, outdir: str, options: BakeOptions, *,
               low_options: LowOptions | None = None, cage_path: str | None = None, overwrite: bool = False,
               progress: Progress = no_progress, quality: dict | None = None,
               command: list[str] | None = None) -> dict:
    """The `bakery bake` job: load the meshes (making the low when none is given, UVs when the
    low has none), bake, write the maps, the low (when bakery made or changed it) and
    report.json. Returns the report. Nothing is written unless the whole job succeeded.

    cage_path : a cage of the low (needs low_path: a cage is the low with its vertices moved).
    quality : the --quality preset's record for the report (presets.resolve).
    command : the command line that asked for the job, for the report.
    """
    low_options = low_options or LowOptions()
    if cage_path is not None and low_path is None:
        raise InputError("a cage needs its low (--low): a cage is the low with its vertices moved")
    check_outputs(outdir, options, overwrite, with_low=low_path is None)  # fail before the slow part
    timer = Timer()
    progress("load", 0, 2)
    with timer.stage("load"):
        if low_path is not None:
            # a missing low is reported before the (slow) high is read
            low = load_mesh(low_path, what="low mesh", texture=False, uv_set=options.uv_set)
        cage = (load_mesh(cage_path, what="cage mesh", texture=False, uv_set=options.uv_set) if cage_path is not None
                else None)
        high = load_mesh(high_path, what="high mesh", texture=MapKind.COLOR in options.maps)
    progress("load", 2, 2)
    uv_report = None
    resolution = max(options.width, options.height)
    if low_path is None:
        low, uv_report = make_low(high, low_options, resolution, timer, progress)
    elif low.uv is None:
        low, uv_report = unwrap_low(low, low_options, resolution, timer, progress)
    from bakery.bake.udim import tiles as udim_tiles

    numbers = [t.number for t in udim_tiles(low.uv[low.faces], options.udim)]
    if numbers[0] is not None and options.preview:
        options = dataclasses.replace(options, preview=False)
        udim_note = "--preview skipped: the compare sheet reads one map, and this bake has UDIM tiles"
    else:
        udim_note = None
    # a low bakery changed (made, unwrapped, or given normals) is written with what the maps need
    paths = check_outputs(outdir, options, overwrite, with_low=uv_report is not None or low.normals is None,
                          tiles=numbers)
    result = bake_meshes(high, low, options, cage=cage, progress=progress, timer=timer)
    if udim_note:
        result.report["warnings"].append(udim_note)
    if numbers[0] is not None and "low_glb" in paths:
        result.report["warnings"].append("low.glb and low.obj name no maps: glTF and MTL have no UDIM tiles")
    if uv_report is None and low_options.uv != "xatlas":
        result.report["warnings"].append(f"--uv {low_options.uv} ignored: the low has UVs and they are used as they are")
    if uv_report is not None:
        from bakery.low.uv import uv_stats

        with timer.stage("parameterize"):
            uv_report.update(uv_stats(result.low, resolution=resolution))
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
    if quality is not None:
        result.report["settings"]["quality"] = quality
    result.report["inputs"] = {k: os.path.abspath(p) for k, p in (("high", high_path), ("low", low_path),
                                                                  ("cage", cage_path)) if p is not None}
    read = {k: m.source for k, m in (("high", high), ("low", low if low_path is not None else None),
                                     ("cage", cage)) if m is not None and m.source}
    if read:  # what reading did beyond the data: an FBX's unit scale, its axes, the UV set
        result.report["inputs"]["read"] = read
    result.report["bakery"] = {"version": __version__} | ({"command": list(command)} if command else {})
    progress("write", 0, 1)
    write_result(result, paths, options, timer, high=high)
    progress("write", 1, 1)
    return result.report
