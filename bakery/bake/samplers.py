"""What a bake samples at each ray hit: the data a band hands to the channels (HitSamples, or
EverySample for the diagnostics of every ray), and each channel's sampler, a function
``(samples, ctx, counts) -> (width, n) values`` named by its entry in maps.CHANNELS.

ctx is the band's tiles.TileContext (colour source, scenes); counts collects what the sampler
counts (singular tangent frames).
"""

from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np

from bakery.bake import encode as encode_mod


@dataclasses.dataclass
class HitSamples:
    """The samples of a band whose rays hit, components first (m of them).

    P, N, dirs : (3, m) low point, interpolated (unnormalized) low normal, unit ray direction
    frame : (4, m) interpolated low tangent and sign, or None without tangents
    normal : (3, m) unit high normal at the hit
    distance : (m,) signed distance along the ray (positive outward)
    height : (m,) signed distance of the hit from P along the low's unit normal
    face : (m,) high triangle; weights : (w0, w1, w2) (m,) float64 barycentrics in it
    backface : (m,) bool the high normal faces away from the ray direction
    ids : (m,) int64 each sample's index in the map's sample grid (seeds its rays), when a
        channel is seeded; parallel : whether the band may spread its rays over the thread pool
    """

    P: np.ndarray
    N: np.ndarray
    dirs: np.ndarray
    frame: Optional[np.ndarray]
    normal: np.ndarray
    distance: np.ndarray
    height: np.ndarray
    face: np.ndarray
    weights: tuple
    backface: np.ndarray
    ids: Optional[np.ndarray] = None
    parallel: bool = True
    cache: dict = dataclasses.field(default_factory=dict)  # what several samplers derive, made once

    @property
    def points(self) -> np.ndarray:
        """(3, m) the hit points on the high, mesh units."""
        if "points" not in self.cache:
            self.cache["points"] = self.P + self.distance * self.dirs
        return self.cache["points"]

    @property
    def bary(self) -> np.ndarray:
        """(m, 3) float64 barycentrics of the hits (made when a channel asks for them)."""
        if "bary" not in self.cache:
            self.cache["bary"] = np.stack(self.weights, axis=1)
        return self.cache["bary"]


@dataclasses.dataclass
class EverySample:
    """Every sample of a band, hit or not (n of them): missed (n,) bool no usable hit;
    backface (n,) bool a hit on a surface facing away from the ray; overlapped (n,) bool
    covered by more than one low triangle's UVs (or None: no sample is)."""

    missed: np.ndarray
    backface: np.ndarray
    overlapped: Optional[np.ndarray] = None


def _shading_normal(s: HitSamples, ctx) -> np.ndarray:
    """(3, m) the high's normal at the hits, with its own normal maps applied when it has them
    (the normal and object_normal maps record this one)."""
    surface = ctx.surface
    if surface is None or surface.detail is None:
        return s.normal
    if "mapped" not in s.cache:
        s.cache["mapped"] = surface.mapped_normals(s.normal, s.face, s.bary)
    return s.cache["mapped"]


def _tangent(vectors: np.ndarray, s: HitSamples, counts: dict) -> np.ndarray:
    """World unit vectors (3, m) in the low's tangent frames at the samples."""
    c, singular = encode_mod.tangent_space(vectors, s.N, s.frame[0:3], np.where(s.frame[3] >= 0, 1.0, -1.0))
    counts["singular_frames"] = singular
    return c


def sample_normal(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    return _tangent(_shading_normal(s, ctx), s, counts)


def sample_color(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    return ctx.color_fn(s.face, s.bary, s.points.T).T  # at the hit points, object space


def sample_curvature(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    """The mean curvature of the high's triangle at each hit."""
    return ctx.surface.curvature[s.face][None, :]


def sample_position(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    return s.points


def sample_id(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    """The hit's label: its face's (material, part), or its nearest corner's (vertex colours)."""
    ids = ctx.surface.ids
    if ids.face is not None:
        return ids.face[s.face].astype(np.float64)[None, :]
    corner = np.argmax(np.stack(s.weights), axis=0)
    return ids.vertex[ctx.high_faces[s.face, corner]].astype(np.float64)[None, :]


def sample_opacity(e: "EverySample", ctx, counts: dict) -> np.ndarray:
    return (~e.missed).astype(np.float64)[None, :]


def _material(channel):
    def sample(s: HitSamples, ctx, counts: dict) -> np.ndarray:
        return ctx.surface.material(channel, s.face, s.bary).T
    sample.__name__ = f"sample_{channel}"
    sample.__doc__ = f"The high's material {channel} at the hits (its textures at the hit's UV, times factors)."
    return sample


sample_roughness = _material("roughness")
sample_metallic = _material("metallic")
sample_emissive = _material("emissive")


def sample_height(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    return s.height[None, :]


def sample_object_normal(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    return _shading_normal(s, ctx)


def sample_distance(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    return s.distance[None, :]


def sample_misses(e: EverySample, ctx, counts: dict) -> np.ndarray:
    """(1, missed, back-face hit, UV overlap) of every sample: averaged, the coverage and the
    fractions."""
    over = np.zeros(len(e.missed)) if e.overlapped is None else e.overlapped
    return np.stack([np.ones(len(e.missed)), e.missed, e.backface, over])


def _at_hits(s: HitSamples, ctx):
    """Hit points (3, m) and their triangles' geometric normals (3, m), on the shading normal's
    side (made once for all the light maps of a band)."""
    if "geometric" not in s.cache:
        from bakery.mesh import face_normals

        geometric = face_normals(ctx.high_vertices, ctx.high_faces[s.face])[0].T
        geometric *= np.where(encode_mod.dot3(geometric, s.normal) < 0, -1.0, 1.0)
        s.cache["geometric"] = geometric
    return s.points, s.cache["geometric"]


def rays_per_sample(rays: int, supersample: int) -> int:
    """A texel's `rays` divided between its K x K samples (at least one each)."""
    return max(1, -(-rays // (supersample * supersample)))


def _texel_ids(s: HitSamples, ctx):
    """The samples' ray seeds: their own index without supersampling; with it, (2, m) their
    texel's index and their place in the texel's K x K grid (so a texel's samples divide one
    set of rays between them)."""
    K = ctx.supersample
    if K == 1:
        return s.ids
    row, col = np.divmod(s.ids, ctx.W * K)
    return np.stack([(row // K) * ctx.W + col // K, (row % K) * K + col % K])


def _lobe(sampler, caster, s: HitSamples, ctx, counts: dict, texel_rays: int | None = None, **kw):
    lm = ctx.light
    points, geometric = _at_hits(s, ctx)
    K = ctx.supersample
    rays = rays_per_sample(texel_rays or lm.rays, K)
    counts["ao_rays"] = counts.get("ao_rays", 0) + s.normal.shape[1] * rays
    return sampler(caster, points, s.normal, geometric, _texel_ids(s, ctx), rays=rays, distance=lm.distance,
                   seed=lm.seed, parallel=s.parallel, share=K * K, **kw)


def _occlusion_rays(s: HitSamples, ctx, counts: dict):
    """(AO (m,), bent direction (3, m) or None) at the hits, from one set of rays for both maps."""
    if "ao" not in s.cache:
        from bakery.bake.occlusion import ambient_occlusion

        bent = any(ch.name == "bent_normal" for ch in ctx.channels)
        out = _lobe(ambient_occlusion, ctx.light.occluders, s, ctx, counts, bent=bent)
        s.cache["ao"] = out if bent else (out, None)
    return s.cache["ao"]


def sample_ao(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    """Ambient occlusion at the hits (occlusion.py), the rays starting off the hit triangle;
    each texel's rays divided between its supersamples."""
    return _occlusion_rays(s, ctx, counts)[0][None, :]


def sample_bent_normal(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    """The cosine-weighted mean unoccluded direction of the AO rays (the same rays when ao is
    baked too), in the low's tangent frames; the shading normal where every ray is blocked."""
    return _tangent(_occlusion_rays(s, ctx, counts)[1], s, counts)


def sample_thickness(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    """Thickness at the hits: how far rays travel inside the high (occlusion.py)."""
    from bakery.bake.occlusion import thickness

    return _lobe(thickness, ctx.light.high, s, ctx, counts, texel_rays=ctx.light.thickness_rays)[None, :]


def sample_light(s: HitSamples, ctx, counts: dict) -> np.ndarray:
    """Irradiance at the hits from the bake's lights, with shadow rays (occlusion.py)."""
    from bakery.bake.occlusion import light_map

    lm = ctx.light
    points, geometric = _at_hits(s, ctx)
    if lm.tracer is not None:
        return _bounced_light(s, ctx, counts, points, geometric)
    counts["shadow_rays"] = counts.get("shadow_rays", 0) + s.normal.shape[1] * len(lm.lights)
    return light_map(lm.occluders, points, s.normal, geometric, lm.lights, parallel=s.parallel)[None, :]


def _bounced_light(s: HitSamples, ctx, counts: dict, points, geometric) -> np.ndarray:
    """Irradiance with bounced light: the mean of paths from each hit (bakery lightmap's
    estimator), a texel's --ao-rays paths divided between its supersamples and seeded by it."""
    lm = ctx.light
    K = ctx.supersample
    paths = rays_per_sample(lm.rays, K)
    m = s.normal.shape[1]
    ids = _texel_ids(s, ctx)
    texel, place = (ids, np.zeros(m, np.int64)) if K == 1 else (ids[0], ids[1])
    before = lm.tracer.rays
    E, _, _ = lm.tracer.paths(points.T, s.normal.T, geometric.T, np.asarray(texel, np.int64), place * paths,
                              np.full(m, paths, np.int64))
    counts["light_rays"] = counts.get("light_rays", 0) + int(lm.tracer.rays - before)
    return (E @ np.array([0.2126, 0.7152, 0.0722]) / paths)[None, :]
