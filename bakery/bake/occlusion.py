"""Light at the high's surface, by ray casting: ambient occlusion and lit light maps with Embree
occlusion (any-hit) queries, thickness with closest-hit queries into the mesh.

AO at a point with shading normal n is the cosine-weighted fraction of the hemisphere around n
whose rays reach the occlusion distance D without hitting anything:

    AO = (1 / pi) * integral over the hemisphere of V(w) (n . w) dw,   1 = open, 0 = closed,

estimated with K rays drawn from the cosine-weighted hemisphere (so AO is the fraction of them
that are free). The K directions of a sample are a Hammersley point set, mapped to the
hemisphere and shifted (Cranley-Patterson rotation) by an offset hashed from the sample's own
index in the map and the seed: low-discrepancy within a sample, decorrelated between samples,
and the same bytes on every run and machine. Rays start 1e-5 of the scene's half-diagonal off
the surface, along the hit triangle's geometric normal: a distance relative to the scene, so
no ray hits its own triangle at any scale.

A light map holds the irradiance E = sum over lights of I max(0, n . l) / s^2 V (point lights at
distance s; directional lights without the 1 / s^2), V the light's visibility from the point (a
shadow ray). Thickness is the mean distance K rays travel inside the mesh from the point (a
cosine lobe around -n), each at most D, divided by D: 0 thin, 1 thick (as Substance defines it).
"""

from __future__ import annotations

import numpy as np

from bakery.mesh import mix64

# rays per occlusion call: large batches keep Embree busy, small enough for bounded memory
_BATCH = 1 << 20
_OFFSET = 1e-5  # start off the surface, in units of the scene's half-diagonal


def hammersley(k: int) -> np.ndarray:
    """(k, 2) float64 Hammersley points in [0, 1)^2: (i / k, radical inverse of i in base 2)."""
    i = np.arange(k, dtype=np.uint64)
    bits = i.copy()
    # reverse the 32 low bits
    bits = ((bits & np.uint64(0x55555555)) << np.uint64(1)) | ((bits >> np.uint64(1)) & np.uint64(0x55555555))
    bits = ((bits & np.uint64(0x33333333)) << np.uint64(2)) | ((bits >> np.uint64(2)) & np.uint64(0x33333333))
    bits = ((bits & np.uint64(0x0F0F0F0F)) << np.uint64(4)) | ((bits >> np.uint64(4)) & np.uint64(0x0F0F0F0F))
    bits = ((bits & np.uint64(0x00FF00FF)) << np.uint64(8)) | ((bits >> np.uint64(8)) & np.uint64(0x00FF00FF))
    bits = ((bits & np.uint64(0x0000FFFF)) << np.uint64(16)) | ((bits >> np.uint64(16)) & np.uint64(0x0000FFFF))
    return np.stack([(i.astype(np.float64) + 0.5) / k, bits.astype(np.float64) / 2.0 ** 32], axis=1)


def hash_unit(ids: np.ndarray, seed: int, salt: int) -> np.ndarray:
    """(n,) float64 in [0, 1): a splitmix64 hash of integer ids, the seed and a salt."""
    with np.errstate(over="ignore"):
        z = np.asarray(ids, dtype=np.uint64) + np.uint64((seed * 0x9E3779B97F4A7C15 + salt * 0xBF58476D1CE4E5B9)
                                                           & 0xFFFFFFFFFFFFFFFF)
    z = mix64(z)
    return (z >> np.uint64(11)).astype(np.float64) / float(1 << 53)


def orthonormal_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents (3, m) completing unit normals n (3, m) to a right-handed frame
    (Duff et al. 2017, branchless)."""
    x, y, z = n
    s = np.where(z >= 0, 1.0, -1.0)
    a = -1.0 / (s + z)
    b = x * y * a
    return np.stack([1.0 + s * x * x * a, s * b, -s * x]), np.stack([b, s + y * y * a, -y])


def sobol2(n: int) -> np.ndarray:
    """(n, 2) float64: the first n points of the two-dimensional Sobol' sequence (van der
    Corput's radical inverse, and the dimension of the polynomial x + 1: Pascal's matrix), a
    (0, 2)-sequence in base 2: every block of 2^m consecutive points aligned at a multiple of
    2^m is a (0, m, 2)-net, as is their union."""
    i = np.arange(n, dtype=np.uint64)
    x1 = np.zeros(n, np.uint64)
    x2 = np.zeros(n, np.uint64)
    v = 1 << 31
    for k in range(32):
        bit = (i >> np.uint64(k)) & np.uint64(1)
        x1 ^= bit * np.uint64(1 << (31 - k))
        x2 ^= bit * np.uint64(v)
        v ^= v >> 1
    return np.stack([x1.astype(np.float64), x2.astype(np.float64)], axis=1) / 2.0 ** 32


def texel_patterns(rays: int, share: int) -> np.ndarray:
    """(share, rays, 2) float64 the ray pattern of each of a texel's `share` samples: share 1,
    the Hammersley set of rays points; more, consecutive blocks of rays points of the Sobol'
    (0, 2)-sequence, so that each sample's rays are a low-discrepancy set of their own (a texel
    on a chart's edge, some of whose samples miss, is not biased towards a part of the sky) and
    the texel's rays together are one."""
    if share == 1:
        return hammersley(rays)[None]
    return sobol2(rays * share).reshape(share, rays, 2)


def _hemisphere(normals: np.ndarray, ids: np.ndarray, seed: int, pattern: np.ndarray,
                sub: np.ndarray | None = None) -> np.ndarray:
    """(m, K, 3) float32 cosine-weighted directions around unit normals (3, m): K points of
    the pattern shifted by a hash of each sample's id (its texel's, when a texel's samples share
    one set of rays); pattern (S, K, 2), sample i taking pattern[sub[i]] (sub None: S is 1).

    A point (u1, u2) maps to r = sqrt(u1), phi = 2 pi u2, direction (r cos phi, r sin phi,
    sqrt(1 - u1)) in the normal's frame. The shift of u2 is a rotation of the azimuth, so the
    pattern's cos and sin are computed once and rotated per sample (no transcendental per ray).
    """
    t1, t2 = orthonormal_basis(normals)
    s1, s2 = hash_unit(ids, seed, 1), hash_unit(ids, seed, 2)
    mine = pattern[0][None] if sub is None else pattern[sub]  # (1 or m, K, 2)
    u1 = mine[:, :, 0].astype(np.float32) + s1[:, None].astype(np.float32)
    u1 -= np.floor(u1)  # the radial coordinate, shifted modulo 1
    r = np.sqrt(u1)
    lz = np.sqrt(np.maximum(np.float32(1.0) - u1, np.float32(0.0)))
    cp_all, sp_all = (f(2 * np.pi * pattern[:, :, 1]).astype(np.float32) for f in (np.cos, np.sin))
    cp, sp = (cp_all[0][None], sp_all[0][None]) if sub is None else (cp_all[sub], sp_all[sub])
    cs, ss = (f(2 * np.pi * s2).astype(np.float32)[:, None] for f in (np.cos, np.sin))
    lx = r * (cp * cs - sp * ss)  # r cos(phi_pattern + phi_shift)
    ly = r * (sp * cs + cp * ss)
    t1, t2, nn = (np.asarray(a, np.float32) for a in (t1, t2, normals))
    d = np.empty(u1.shape + (3,), np.float32)
    for c in range(3):  # world direction = lx t1 + ly t2 + lz n, component by component
        out = d[..., c]
        np.multiply(lx, t1[c][:, None], out=out)
        out += ly * t2[c][:, None]
        out += lz * nn[c][:, None]
    return d


def _lobe_batches(caster, points, normals, geometric, ids, rays: int, seed: int, inward: bool, share: int = 1):
    """The K rays of each sample around n (or -n, inward), in batches of about a million:
    yields (lo, hi, origins (k K, 3), dirs (k K, 3)) in the caster's local float32 frame, for the
    samples lo:hi, the origins moved off the surface along the geometric normal (in, inward).

    share : samples per texel (K x K supersampling) that divide one texel's set of rays
    between them: ids are then (texel id, sample in texel) pairs as (2, m)."""
    pattern = texel_patterns(rays, share)
    texel, sub = (ids, None) if share == 1 else (ids[0], ids[1])
    side = -1.0 if inward else 1.0
    local = caster.to_local(points.T) + np.float32(side * _OFFSET) * geometric.T.astype(np.float32)
    per = max(1, _BATCH // rays)
    for lo in range(0, points.shape[1], per):
        hi = min(points.shape[1], lo + per)
        d = _hemisphere(side * normals[:, lo:hi], texel[lo:hi], seed, pattern,
                        None if sub is None else sub[lo:hi]).reshape(-1, 3)
        yield lo, hi, np.repeat(local[lo:hi], rays, axis=0), d


def ambient_occlusion(caster, points: np.ndarray, normals: np.ndarray, geometric: np.ndarray, ids: np.ndarray, *,
                      rays: int, distance: float, seed: int = 0, parallel: bool = True, share: int = 1,
                      bent: bool = False):
    """(m,) AO in [0, 1] at surface points.

    caster : rays.RayCaster of the occluders; points (3, m) mesh units; normals (3, m) unit
    shading normals; geometric (3, m) unit geometric normals on the same side; ids (m,) int,
    each sample's own index (seeds its directions), or with share > 1 (2, m): its texel's index
    and its place among the texel's share samples, which divide one low-discrepancy set of
    rays * share directions between them; rays : K per sample; distance : D, mesh units.
    bent : also return the bent normals, (3, m) the unit mean of the free directions (the
    cosine-weighted mean unoccluded direction: the rays are cosine-distributed), the shading
    normal where none is free: (AO, bent).
    """
    out = np.empty(points.shape[1])
    mean = np.empty((3, points.shape[1])) if bent else None
    tfar = np.float32(distance / caster.scale)
    for lo, hi, o, d in _lobe_batches(caster, points, normals, geometric, ids, rays, seed, inward=False,
                                      share=share):
        blocked = caster.occluded_local(o, d, np.full(len(o), tfar, np.float32), parallel=parallel)
        out[lo:hi] = 1.0 - blocked.reshape(hi - lo, rays).mean(axis=1)
        if bent:
            # the free directions summed per sample, one small matrix product each (the
            # directions are in mesh axes: the caster's local frame only moves and scales)
            free = (~blocked).reshape(hi - lo, 1, rays).astype(np.float32)
            mean[:, lo:hi] = np.matmul(free, d.reshape(hi - lo, rays, 3))[:, 0, :].T
    if not bent:
        return out
    length = np.sqrt((mean * mean).sum(axis=0))
    unit = np.where(length > 1e-12, mean / np.where(length > 1e-12, length, 1.0), normals)
    return out, unit


def thickness(caster, points: np.ndarray, normals: np.ndarray, geometric: np.ndarray, ids: np.ndarray, *,
              rays: int, distance: float, seed: int = 0, parallel: bool = True, share: int = 1) -> np.ndarray:
    """(m,) thickness in [0, 1] at surface points (arguments as :func:`ambient_occlusion`): the
    mean of min(t, D) / D over K rays into the mesh around -n, t the distance to the first
    surface they meet (D where they meet none)."""
    out = np.empty(points.shape[1])
    reach = np.float32(distance / caster.scale)
    for lo, hi, o, d in _lobe_batches(caster, points, normals, geometric, ids, rays, seed, inward=True,
                                      share=share):
        prim, t = caster.raw(o, d, np.full(len(o), reach, np.float32), parallel=parallel)[:2]
        travelled = np.where(prim >= 0, np.minimum(t, reach), reach) / reach
        out[lo:hi] = travelled.reshape(hi - lo, rays).mean(axis=1)
    return out


def light_map(caster, points: np.ndarray, normals: np.ndarray, geometric: np.ndarray, lights, *,
              parallel: bool = True) -> np.ndarray:
    """(m,) irradiance at surface points (points, normals, geometric as :func:`ambient_occlusion`).

    lights : iterable of (kind, (x, y, z), intensity), kind "point" (a position, mesh units) or
    "directional" (the direction towards the light). Each lit point casts a shadow ray to each
    light, against the occluders."""
    m = points.shape[1]
    E = np.zeros(m)
    local = caster.to_local(points.T) + np.float32(_OFFSET) * geometric.T.astype(np.float32)
    for kind, where, intensity in lights:
        where = np.asarray(where, dtype=np.float64)
        if kind == "point":
            to = where[:, None] - points
            s2 = np.maximum(np.einsum("ij,ij->j", to, to), 1e-300)
            s = np.sqrt(s2)
            ldir, falloff, reach = to / s, intensity / s2, s / caster.scale
        else:
            ldir = np.repeat((where / np.linalg.norm(where))[:, None], m, axis=1)
            falloff, reach = np.full(m, float(intensity)), np.full(m, 4.0)  # across the whole scene
        ndl = np.maximum(np.einsum("ij,ij->j", normals, ldir), 0.0)
        lit = np.flatnonzero(ndl > 0)
        if lit.size:
            blocked = caster.occluded_local(np.ascontiguousarray(local[lit]), ldir[:, lit].T.astype(np.float32),
                                            (reach[lit] * (1.0 - 1e-6)).astype(np.float32), parallel=parallel)
            E[lit] += np.where(blocked, 0.0, falloff[lit] * ndl[lit])
    return E
