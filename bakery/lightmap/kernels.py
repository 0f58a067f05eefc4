"""The path tracer's work, compiled with numba (cached on disk after the first run).

`trace_paths` gives each core tasks of whole texel points, about 256 paths, and follows a
task's paths one vertex at a time, all of them: passes computing their samples (at a later
vertex the emitter rows of all the paths at once, each emitter triangle's weight from every
path's point in a loop the processor runs in SIMD lanes: emitter_rows; the bounces' directions
the same way: _bounces), a pass casting
their rays through Embree's C entry points (on the RayCaster's own scene: no arrays of rays in
between, no Python per step; shadow rays and bounces each gathered into packets of the widest
the processor traces natively, 16 rays with AVX-512 (rtcOccluded16 and rtcIntersect16), else 8
(rtcOccluded8 and rtcIntersect8), else one at a time,
rtcOccluded1 and rtcIntersect1: the same hits), a pass over the hits; each point's paths summed
where they end. At the first vertex a point's paths share its position and normal: what the
emitter sample takes from them alone (the emitters' weights, a near triangle's solid angle) is
made once for them all (emitter_sample_kept); where the emitters are few enough for the
texel's paths to pay for it, the texel chooses among them exactly, once for all its points,
from their mean (exact_weights: each triangle by its radiance x its cosine-weighted solid
angle, Lambert's formula; exact_pdf). At each vertex: next-event estimation (a shadow ray to
every punctual light, one to a point of the emitters, weighted against the bounce's chance of
the same point by the power heuristic), the bounce (cosine-weighted) and its hit: the sky
where it misses, the emission it finds (weighted the other way), the albedo, Russian roulette,
the next vertex.
The arrays the kernel reads are bundled in named tuples (Geometry, Shading, Lights, Emitters,
Sky) built by tracer.py.

Random numbers: at a texel's own point (the first vertex) its paths take low-discrepancy
numbers (the bounce the Sobol' (0, 2)-sequence, the emitter sample Halton's in bases 3, 5 and
7, over the texel's path index, shifted per texel), deeper vertices three draws each of the
path's SplitMix64 stream (seeded by a hash of texel, path and seed; vertex v takes draws 3v ..
3v + 2), each cut into two 32-bit numbers: the same bytes on every run and machine, however the
work is split.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array

Geometry = namedtuple("Geometry", "V F VN FN flat two_sided emits row center inv_scale offset")
Shading = namedtuple("Shading", "material albedo emission color_tex emission_tex tex_flat tex_off tex_w tex_h uv")
Lights = namedtuple("Lights", "kind pos dir col cos_out cos_in far")
Emitters = namedtuple("Emitters", "k faces tri nrm area rad two power start centre radius axis cos_b sin_b "
                      "c_power c_two cluster coarse size cum edge2 cen fac etex")
Sky = namedtuple("Sky", "mode color cube")  # mode 0 none, 1 uniform, 2 cube (6, h, w, 3)

# what emitter_sample_kept keeps of one point for the next sample from it: key (3,) the point
# whose cluster weights w[0] holds, the point and the cluster whose triangle weights w[1] holds;
# total (2,) their sums; w (2, max(size, clusters)); solid (k, _KS) emitter row r's _near_solid
# from the point solid_key[r] (emitters chosen among by solid angle, not coarse, or by
# exact_weights; else (1, _KS), unused): its columns 0-10 _near_solid's values, _KS_ARVO.. the
# six of _arvo_setup, _KS_COS.. (exact only) the three corner cosines. A key 0 is no point.
Cache = namedtuple("Cache", "key total w solid solid_key")
_KS_ARVO, _KS_COS, _KS = 11, 17, 20


@njit(cache=True)
def new_cache(em, exact):
    """An empty Cache for the emitters em (exact: a texel's first vertex chooses among them by
    exact_weights)."""
    rows = 1 if em.coarse and not exact else max(em.k, 1)
    return Cache(np.zeros(3, np.int64), np.zeros(2), np.zeros((2, max(em.size, len(em.start) - 1, 1))),
                 np.zeros((rows, _KS)), np.zeros(rows, np.int64))


# the kernel's floating point: a * b + c fused, division by a reciprocal, the sign of a zero free;
# never the assumption that no value is NaN or infinite (the checks for them must stay). With
# numpy's error model a division by zero gives inf or NaN instead of raising: no test and branch
# at every division (the kernel guards its own denominators).
_FAST = {'contract', 'arcp', 'nsz'}
SOLID_MIN = 1e-3  # sr: a near triangle covering less is sampled by area (emitters.py)
SOLID_MIN_EXACT = 1e-4  # sr: the same at a texel's points with exact weights (emitter_sample_kept)
EXACT_FLOOR = 1.0 / 64  # the share of a texel's exact emitter choice spread evenly over all rows
_FACE_AXES = np.array([[0, 1, 2, -1, 1, -1], [0, -1, 2, 1, 1, -1], [1, 1, 0, 1, 2, 1], [1, -1, 0, 1, 2, -1],
                       [2, 1, 0, 1, 1, -1], [2, -1, 0, -1, 1, -1]], np.int64)  # preview.cube.FACES
_K1 = np.uint64(0x9E3779B97F4A7C15)
_K2 = np.uint64(0xC2B2AE3D27D4EB4F)
_K3 = np.uint64(0x165667B19E3779F9)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


# -- numbers -------------------------------------------------------------------------------------------

@njit(cache=True, inline="always")
def _mix(z):
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always")
def _hash64(a, b, c):
    return _mix(np.uint64(a) * _K1 + _mix(np.uint64(b) * _K2 + np.uint64(c) * _K3))


@njit(cache=True, inline="always")
def hash3(a, b, c):
    """A uniform number in [0, 1) from three non-negative integers."""
    return float(_hash64(a, b, c) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def _halves(base, k):
    """Two uniform numbers in [0, 1) (32 bits each) from draw k of the SplitMix64 stream
    seeded by base: _mix(base + (k + 1) x the golden ratio)."""
    z = _mix(base + np.uint64(k + 1) * _K1)
    return (float(z >> np.uint64(32)) * (1.0 / 4294967296.0),
            float(z & np.uint64(0xFFFFFFFF)) * (1.0 / 4294967296.0))


@njit(cache=True)
def sobol2(j):
    """The j-th point of the 2D Sobol' sequence (van der Corput, then Pascal's matrix)."""
    x1 = 0
    x2 = 0
    v = 1 << 31
    for k in range(32):
        if (j >> k) & 1:
            x1 ^= 1 << (31 - k)
            x2 ^= v
        v ^= v >> 1
    return x1 * (1.0 / 4294967296.0), x2 * (1.0 / 4294967296.0)


@njit(cache=True)
def radical_inverse(j, base):
    out = 0.0
    f = 1.0 / base
    while j > 0:
        out += f * (j % base)
        j //= base
        f /= base
    return out


@njit(cache=True, inline="always")
def _frac(x):
    return x - math.floor(x)


# -- small vector helpers ------------------------------------------------------------------------------

@njit(cache=True, inline="always")
def _dot(a0, a1, a2, b0, b1, b2):
    return a0 * b0 + a1 * b1 + a2 * b2


@njit(cache=True, inline="always")
def _basis(n0, n1, n2):
    """Two unit tangents completing a unit normal (Duff et al. 2017)."""
    s = math.copysign(1.0, n2)
    a = -1.0 / (s + n2)
    b = n0 * n1 * a
    return 1.0 + s * n0 * n0 * a, s * b, -s * n0, b, s + n1 * n1 * a, -n1


@njit(cache=True, inline="always")
def sincos_turns(t):
    """(sin, cos) of 2 pi t for t in [0, 1], to 2e-10, without a branch (a random angle's
    quadrant, tested, mispredicts: ~25 cycles a call): of theta = pi (t - 1/2) in [-pi/2, pi/2]
    by Taylor polynomials to the 15th and 14th powers, then the double angle (2 pi t = 2 theta
    + pi)."""
    th = (t - 0.5) * math.pi
    x2 = th * th
    s = th * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0 * (
        1.0 - x2 / 110.0 * (1.0 - x2 / 156.0 * (1.0 - x2 / 210.0)))))))
    c = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0 * (
        1.0 - x2 / 90.0 * (1.0 - x2 / 132.0 * (1.0 - x2 / 182.0))))))
    return -2.0 * s * c, 2.0 * s * s - 1.0


_ATAN = (0.9999999999992716, -0.3333333327839156, 0.19999993189346602, -0.14285391272652326,
         0.11103535112082505, -0.08993218832180719, 0.06977011483341528, -0.03770183833030796)


@njit(cache=True, inline="always")
def atan2_upper(y, x):
    """atan2(y, x) for y >= 0, in [0, pi], to 3e-13, without a branch (libm's takes ~55 cycles
    a call on random angles, mostly mispredicted branches): the octant folded by min, max and
    sign blends, then atan(w) = w P(w^2) on |w| <= tan(pi / 8), P fitted on Chebyshev nodes."""
    ax = abs(x)
    mn = min(y, ax)
    mx = max(y, ax)
    if mx <= 0:  # atan2(0, +-0), as libm has it
        return 0.0 if math.copysign(1.0, x) > 0 else math.pi
    big = 0.5 + math.copysign(0.5, mn - 0.41421356237309503 * mx)  # 1 where mn / mx > tan(pi / 8)
    w = (mn - big * mx) / (mx + big * mn)  # mn / mx, or (mn - mx) / (mn + mx)
    s = w * w
    p = _ATAN[7]
    for k in range(6, -1, -1):
        p = p * s + _ATAN[k]
    r = w * p + big * (0.25 * math.pi)  # atan(mn / mx)
    r += (0.5 + math.copysign(0.5, y - ax)) * (0.5 * math.pi - 2.0 * r)  # atan(y / |x|)
    return r + (0.5 - math.copysign(0.5, x)) * (math.pi - 2.0 * r)


@njit(cache=True, inline="always")
def _sqrt32(x):
    """A square root in float32 (half the cost of float64's) where 7 digits are all there
    is: of a random number (32 bits), of 1 - cos^2 for a direction's sine (the rays are
    float32)."""
    return float(math.sqrt(np.float32(x)))


@njit(cache=True, inline="always")
def _cosine(n0, n1, n2, u1, u2):
    t0, t1, t2, s0, s1, s2 = _basis(n0, n1, n2)
    r = _sqrt32(u1)
    sp, cp = sincos_turns(u2)
    lx, ly, lz = r * cp, r * sp, _sqrt32(max(1.0 - u1, 0.0))
    return lx * t0 + ly * s0 + lz * n0, lx * t1 + ly * s1 + lz * n1, lx * t2 + ly * s2 + lz * n2


# -- the emitters ------------------------------------------------------------------------------------------

@njit(cache=True, inline="always")
def _cluster_weight(em, c, x0, x1, x2, n0, n1, n2):
    """A cluster's importance from x (normal n): its power times bounds of the cosines at both
    ends over its squared distance; 0 only where nothing of it can light x."""
    v0 = em.centre[c, 0] - x0
    v1 = em.centre[c, 1] - x1
    v2 = em.centre[c, 2] - x2
    d2 = v0 * v0 + v1 * v1 + v2 * v2
    d = math.sqrt(d2)
    r = em.radius[c]
    if d <= r:
        return em.c_power[c] / max(r * r, 1e-300)
    sin_a = min(r / d, 1.0)
    cos_a = math.sqrt(1.0 - sin_a * sin_a)
    w0, w1, w2 = v0 / d, v1 / d, v2 / d
    horizon = _cone_bound(_dot(w0, w1, w2, n0, n1, n2), cos_a, sin_a)
    if horizon <= -1e-9:
        return 0.0
    facing = 1.0
    if not em.c_two[c]:
        cos_pb = _cone_bound(-_dot(w0, w1, w2, em.axis[c, 0], em.axis[c, 1], em.axis[c, 2]), em.cos_b[c], em.sin_b[c])
        facing = _cone_bound(cos_pb, cos_a, sin_a)
        if facing <= -1e-9:
            return 0.0
    return _cluster_weight_of(em.c_power[c], r, d2, horizon, facing)


@njit(cache=True, inline="always")
def _cone_bound(cos_t, cos_a, sin_a):
    """The largest cosine between a direction at angle t from an axis (cos_t) and the
    directions within angle a of that axis (cos_a, sin_a): 1 where t <= a, else cos(t - a)."""
    return 1.0 if cos_t >= cos_a else cos_t * cos_a + math.sqrt(max(1.0 - cos_t * cos_t, 0.0)) * sin_a


@njit(cache=True, inline="always")
def _cluster_weight_of(power, r, d2, horizon, facing):
    """_cluster_weight from a point outside the cluster's bounding sphere (radius r, squared
    distance d2 to its centre) by _cone_bound's bounds at x (horizon) and at the cluster
    (facing): never below 1e-12 of the power over the distance squared."""
    base = power / max(d2, r * r)
    return max(base * max(horizon, 0.0) * max(facing, 0.0), 1e-12 * base)


@njit(cache=True, inline="always")
def _triangle_weight(em, t, x0, x1, x2, n0, n1, n2):
    """The importance of emitter row t from x (normal n): its radiance x its solid angle (taken
    as area x cosine / distance^2 at its centroid, at most 2 pi) x (its corners' largest height
    above x's horizon over the centroid's distance, at most 1, + 1e-3); 0 where x is behind it
    or it is wholly below x's horizon (_triangle_facing, then _triangle_weight_of, of row t's
    _triangle_data; the rows x cannot see cost no square root)."""
    td = _triangle_data(em, t)
    h, up, seen = _triangle_facing(td, x0, x1, x2, n0, n1, n2)
    if not seen:
        return 0.0
    return _triangle_weight_of(td, h, up, x0, x1, x2)


@njit(cache=True, inline="always")
def _triangle_data(em, t):
    """Emitter row t's numbers _triangle_facing and _triangle_weight_of take, a tuple: read once
    for a loop over many points (_triangle_weight_lanes)."""
    return (em.tri[t, 0, 0], em.tri[t, 0, 1], em.tri[t, 0, 2], em.tri[t, 1, 0], em.tri[t, 1, 1], em.tri[t, 1, 2],
            em.tri[t, 2, 0], em.tri[t, 2, 1], em.tri[t, 2, 2], em.nrm[t, 0], em.nrm[t, 1], em.nrm[t, 2],
            em.cen[t, 0], em.cen[t, 1], em.cen[t, 2], em.rad[t], em.area[t], em.two[t])


@njit(cache=True, inline="always")
def _triangle_facing(td, x0, x1, x2, n0, n1, n2):
    """(x's height over the plane of the row whose _triangle_data is td, its corners' largest
    height over x's horizon, whether x is in front of it (or it is two-sided) and it rises
    above the horizon)."""
    a0, a1, a2, b0, b1, b2, c0, c1, c2, m0, m1, m2, _, _, _, _, _, two = td
    A0, A1, A2 = a0 - x0, a1 - x1, a2 - x2
    h = -_dot(A0, A1, A2, m0, m1, m2)
    up = max(max(_dot(A0, A1, A2, n0, n1, n2), _dot(b0 - x0, b1 - x1, b2 - x2, n0, n1, n2)),
             _dot(c0 - x0, c1 - x1, c2 - x2, n0, n1, n2))
    return h, up, ((h > 0) | two) & (up > 0)


@njit(cache=True, inline="always")
def _triangle_weight_of(td, h, up, x0, x1, x2):
    """_triangle_weight from _triangle_data td and _triangle_facing's h and up, without a
    branch (0 where x is at its centroid)."""
    e0, e1, e2, rad, area = td[12], td[13], td[14], td[15], td[16]
    v0, v1, v2 = e0 - x0, e1 - x1, e2 - x2
    d2 = v0 * v0 + v1 * v1 + v2 * v2
    inv = 1.0 / (d2 * math.sqrt(d2))  # 1 / d^3
    w = rad * min(area * abs(h) * inv, 2.0 * math.pi) * (min(up * d2 * inv, 1.0) + 1e-3)
    return w if d2 > 0 else 0.0


@njit(cache=True, inline="always")
def _near_solid(em, t, x0, x1, x2, anywhere):
    """Emitter row t's solid angle from x where it is near x (its longest edge longer than x's
    distance to its plane: Cycles' rule; anywhere: at any distance), else 0 (it is sampled by
    area), the unit vectors to its corners (Van Oosterom and Strackee's formula) and their
    triple product's size."""
    a0, a1, a2 = em.tri[t, 0, 0] - x0, em.tri[t, 0, 1] - x1, em.tri[t, 0, 2] - x2
    h = _dot(a0, a1, a2, em.nrm[t, 0], em.nrm[t, 1], em.nrm[t, 2])
    if not anywhere and em.edge2[t] <= h * h:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    b0, b1, b2 = em.tri[t, 1, 0] - x0, em.tri[t, 1, 1] - x1, em.tri[t, 1, 2] - x2
    c0, c1, c2 = em.tri[t, 2, 0] - x0, em.tri[t, 2, 1] - x1, em.tri[t, 2, 2] - x2
    la = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    lb = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    lc = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    if la <= 0 or lb <= 0 or lc <= 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    num = 2.0 * em.area[t] * abs(h)  # |a . (b x c)| = |a . ((b - a) x (c - a))|
    lll = la * lb * lc
    den = lll + _dot(a0, a1, a2, b0, b1, b2) * lc + _dot(a0, a1, a2, c0, c1, c2) * lb \
        + _dot(b0, b1, b2, c0, c1, c2) * la
    inv = 1.0 / lll
    ia, ib, ic = lb * lc * inv, la * lc * inv, la * lb * inv
    return (2.0 * atan2_upper(num, den), a0 * ia, a1 * ia, a2 * ia, b0 * ib, b1 * ib, b2 * ib, c0 * ic, c1 * ic,
            c2 * ic, num * inv)


@njit(cache=True, inline="always")
def _unit3(a0, a1, a2):
    ln = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    if ln <= 0:
        return 0.0, 0.0, 0.0
    return a0 / ln, a1 / ln, a2 / ln


@njit(cache=True, inline="always")
def _arvo_setup(a0, a1, a2, b0, b1, b2, c0, c1, c2, det):
    """What sample_spherical needs of the spherical triangle a, b, c alone (triple product
    det), the same for every sample of it: (the cosine and sine of its angle at a, a . b, the
    unit tangent e at a towards c); a cosine 2 where the triangle is degenerate."""
    ab = _dot(a0, a1, a2, b0, b1, b2)
    ac = _dot(a0, a1, a2, c0, c1, c2)
    p0, p1, p2 = b0 - ab * a0, b1 - ab * a1, b2 - ab * a2  # towards b, tangent at a
    q0, q1, q2 = c0 - ac * a0, c1 - ac * a1, c2 - ac * a2  # towards c
    lp = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    lq = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
    if lp <= 0 or lq <= 0:
        return 2.0, 0.0, 0.0, 0.0, 0.0, 0.0
    inv_pq = 1.0 / (lp * lq)
    cos_a = min(max(_dot(p0, p1, p2, q0, q1, q2) * inv_pq, -1.0), 1.0)
    sin_a = min(det * inv_pq, 1.0)
    il = lp * inv_pq  # 1 / lq
    return cos_a, sin_a, ab, q0 * il, q1 * il, q2 * il


@njit(cache=True, inline="always")
def _arvo_point(a0, a1, a2, b0, b1, b2, area, cos_a, sin_a, ab, e0, e1, e2, u1, u2):
    """sample_spherical's direction at numbers u1, u2 from _arvo_setup's values."""
    if cos_a > 1.5:
        return a0, a1, a2
    sp, cp = sincos_turns(u1 * area / (2.0 * math.pi))  # of u1 x area
    s = sp * cos_a - cp * sin_a  # sin(part - alpha)
    t = cp * cos_a + sp * sin_a  # cos(part - alpha)
    u = t - cos_a
    v = s + sin_a * ab
    den = (v * s + u * t) * sin_a
    if abs(den) < 1e-300:
        den = 1e-300
    q = min(max(((v * t - u * s) * cos_a - v) / den, -1.0), 1.0)
    sq = _sqrt32(max(1.0 - q * q, 0.0))
    h0, h1, h2 = q * a0 + sq * e0, q * a1 + sq * e1, q * a2 + sq * e2
    hb = _dot(h0, h1, h2, b0, b1, b2)
    z = min(max(1.0 - u2 * (1.0 - hb), -1.0), 1.0)
    f0, f1, f2 = _unit3(h0 - hb * b0, h1 - hb * b1, h2 - hb * b2)
    sz = _sqrt32(max(1.0 - z * z, 0.0))
    return z * b0 + sz * f0, z * b1 + sz * f1, z * b2 + sz * f2


@njit(cache=True, inline="always")
def sample_spherical(a0, a1, a2, b0, b1, b2, c0, c1, c2, area, det, u1, u2):
    """A direction uniform over the spherical triangle of unit vectors a, b, c of solid angle
    `area` and triple product |a . (b x c)| = det (Arvo 1995; the angle at a by its sine and
    cosine, no inverse trigonometry: its sine det / (|a x b| |a x c|), exact for thin angles
    where sqrt(1 - cos^2) is not): _arvo_setup, then _arvo_point."""
    cos_a, sin_a, ab, e0, e1, e2 = _arvo_setup(a0, a1, a2, b0, b1, b2, c0, c1, c2, det)
    return _arvo_point(a0, a1, a2, b0, b1, b2, area, cos_a, sin_a, ab, e0, e1, e2, u1, u2)


@njit(cache=True, inline="always")
def _linear(u, a, b):
    """u in [0, 1) mapped to [0, 1) with density proportional to (1 - t) a + t b (a, b > 0)."""
    return min(u * (a + b) / (a + math.sqrt(a * a + u * (b * b - a * a))), 1.0 - 1e-16)


@njit(cache=True, inline="always")
def _bilinear(v1, v2, ca, cb, cc):
    """The density at (v1, v2) in [0, 1]^2 of the bilinear function whose corners are cb at
    v2 = 0, ca at (0, 1) and cc at (1, 1): sample_spherical's b, a and c."""
    return 4.0 * ((1.0 - v2) * cb + v2 * ((1.0 - v1) * ca + v1 * cc)) / (2.0 * cb + ca + cc)


@njit(cache=True, inline="always")
def _warp(u1, u2, ca, cb, cc):
    """sample_spherical's numbers warped to the bilinear density of the cosines ca, cb, cc at
    the corners they map to (_bilinear; Hart et al. 2020, as pbrt-v4 does): directions uniform
    over the solid angle become about cosine-weighted. Returns (v1, v2, the density)."""
    v2 = _linear(u2, 2.0 * cb, ca + cc)
    v1 = _linear(u1, cb + v2 * (ca - cb), cb + v2 * (cc - cb))
    return v1, v2, _bilinear(v1, v2, ca, cb, cc)


@njit(cache=True, inline="always")
def _unwarp(a0, a1, a2, b0, b1, b2, c0, c1, c2, om, d0, d1, d2):
    """The numbers (v1, v2) sample_spherical maps to the direction d in the spherical triangle
    of unit vectors a, b, c of solid angle om: v1 the share of om of the triangle a, b, c' (c'
    where the great circle through b and d crosses the arc from a to c), v2 how far from b
    towards c' d is, by its cosine."""
    e0, e1, e2 = b1 * d2 - b2 * d1, b2 * d0 - b0 * d2, b0 * d1 - b1 * d0  # b x d
    f0, f1, f2 = c1 * a2 - c2 * a1, c2 * a0 - c0 * a2, c0 * a1 - c1 * a0  # c x a
    h0, h1, h2 = _unit3(e1 * f2 - e2 * f1, e2 * f0 - e0 * f2, e0 * f1 - e1 * f0)
    if h0 == 0 and h1 == 0 and h2 == 0:
        return 0.5, 0.0  # d is b
    if _dot(h0, h1, h2, a0 + c0, a1 + c1, a2 + c2) < 0:
        h0, h1, h2 = -h0, -h1, -h2
    g0, g1, g2 = b1 * h2 - b2 * h1, b2 * h0 - b0 * h2, b0 * h1 - b1 * h0  # b x c'
    sub = 2.0 * atan2_upper(abs(_dot(a0, a1, a2, g0, g1, g2)), 1.0 + _dot(a0, a1, a2, b0, b1, b2)
                            + _dot(b0, b1, b2, h0, h1, h2) + _dot(h0, h1, h2, a0, a1, a2))
    hb = _dot(h0, h1, h2, b0, b1, b2)
    v2 = (1.0 - _dot(d0, d1, d2, b0, b1, b2)) / max(1.0 - hb, 1e-300)
    return min(max(sub / om, 0.0), 1.0), min(max(v2, 0.0), 1.0)


@njit(cache=True, inline="always")
def _corner_cosines(ns, row, n0, n1, n2):
    """The cosines at x (normal n) of the corners of kept row's solid angle (_near_solid's unit
    vectors in ns), at least 0.01: the bilinear warp's corners."""
    ca = max(_dot(ns[row, 1], ns[row, 2], ns[row, 3], n0, n1, n2), 0.01)
    cb = max(_dot(ns[row, 4], ns[row, 5], ns[row, 6], n0, n1, n2), 0.01)
    cc = max(_dot(ns[row, 7], ns[row, 8], ns[row, 9], n0, n1, n2), 0.01)
    return ca, cb, cc


@njit(cache=True, inline="always")
def _cluster_weights(em, W, i, x0, x1, x2, n0, n1, n2):
    """Every cluster's weight from x into scratch row W[i, :C]; returns their sum."""
    total = 0.0
    for c in range(len(em.start) - 1):
        w = _cluster_weight(em, c, x0, x1, x2, n0, n1, n2)
        W[i, c] = w
        total += w
    return total


@njit(cache=True, inline="always")
def _triangle_weights(em, W, i, lo, hi, x0, x1, x2, n0, n1, n2):
    """The weights from x of emitter rows lo..hi-1 (a cluster) into scratch row W[i, :hi - lo];
    returns their sum."""
    tt = 0.0
    for t in range(lo, hi):
        w = _triangle_weight(em, t, x0, x1, x2, n0, n1, n2)
        W[i, t - lo] = w
        tt += w
    return tt


@njit(cache=True, inline="always")
def _pick_cluster(em, W, i, total, u0):
    """(cluster, its probability, u0 rescaled within it) by the clusters' weights in W[i]
    (their sum total); (-1, 0, 0) when none can light x."""
    C = len(em.start) - 1
    if total <= 0:
        return -1, 0.0, 0.0
    target = u0 * total
    acc = 0.0
    cl = C - 1
    wc = 0.0
    for c in range(C):
        wc = W[i, c]
        if acc + wc > target or c == C - 1:
            cl = c
            break
        acc += wc
    if wc <= 0:
        return -1, 0.0, 0.0
    return cl, wc / total, min(max((target - acc) / wc, 0.0), 1.0 - 1e-16)


@njit(cache=True, inline="always")
def _by_power(em, lo, hi, u0, x0, x1, x2, n0, n1, n2):
    """(row, its probability) in cluster rows lo..hi-1 of coarse emitters, by power (a binary
    search in the cumulative power); row -1 when the row cannot light x."""
    target = em.cum[lo] + u0 * (em.cum[hi] - em.cum[lo])
    a, b = lo, hi - 1
    while a < b:
        mid = (a + b) // 2
        if em.cum[mid + 1] > target:
            b = mid
        else:
            a = mid + 1
    if _triangle_weight(em, a, x0, x1, x2, n0, n1, n2) <= 0:
        return -1, 0.0
    return a, em.power[a] / max(em.cum[hi] - em.cum[lo], 1e-300)


@njit(cache=True, inline="always")
def _pick_row(W, j, lo, hi, tt, u0):
    """(row, its probability) in cluster rows lo..hi-1 by their weights in W[j] (their sum tt);
    row -1 when none can light x. The first row whose running sum passes the target: counted,
    not searched (no branch on the numbers for the processor to mispredict)."""
    if tt <= 0:
        return -1, 0.0
    target = u0 * tt
    acc = 0.0
    k = 0
    for t in range(hi - lo):
        acc += W[j, t]
        k += acc <= target
    row = lo + min(k, hi - lo - 1)
    wt = W[j, row - lo]
    if wt <= 0:
        return -1, 0.0
    return row, wt / tt


# the emitters' weights from many points at once: one emitter row (or cluster) across a task's
# paths, without branches, so that the compiler gives the loop to the processor's SIMD lanes
# (four points in each square root and division): a row's weight by _triangle_weight's own
# parts, a cluster's by _cluster_weight's (_cone_bound, _cluster_weight_of; its branches spare a
# point at a time the facing bound); the points' positions and normals in the rows 0-5 of PX
# (_LANE_ROWS, n)
_LANE_ROWS = 14  # x, n, the row's number u0, the running sums of _pick_lanes; 12-13: the bounce's numbers


@njit(cache=True, inline="always")
def _triangle_weight_lanes(em, t, PX, WL, n):
    """_triangle_weight of emitter row t from the points PX[:, :n] into WL[t, :n]."""
    td = _triangle_data(em, t)
    for q in range(n):
        x0, x1, x2 = PX[0, q], PX[1, q], PX[2, q]
        h, up, seen = _triangle_facing(td, x0, x1, x2, PX[3, q], PX[4, q], PX[5, q])
        w = _triangle_weight_of(td, h, up, x0, x1, x2)
        WL[t, q] = w if seen else 0.0


@njit(cache=True, inline="always")
def _cluster_weight_lanes(em, c, PX, WL, n):
    """_cluster_weight of cluster c from the points PX[:, :n] into WL[c, :n]."""
    k0, k1, k2 = em.centre[c, 0], em.centre[c, 1], em.centre[c, 2]
    r, power, two = em.radius[c], em.c_power[c], em.c_two[c]
    s0, s1, s2 = em.axis[c, 0], em.axis[c, 1], em.axis[c, 2]
    cb, sb = em.cos_b[c], em.sin_b[c]
    near = power / max(r * r, 1e-300)
    for q in range(n):
        x0, x1, x2 = PX[0, q], PX[1, q], PX[2, q]
        n0, n1, n2 = PX[3, q], PX[4, q], PX[5, q]
        v0, v1, v2 = k0 - x0, k1 - x1, k2 - x2
        d2 = v0 * v0 + v1 * v1 + v2 * v2
        d = math.sqrt(d2)
        sin_a = min(r / d, 1.0)
        cos_a = math.sqrt(1.0 - sin_a * sin_a)
        w0, w1, w2 = v0 / d, v1 / d, v2 / d
        horizon = _cone_bound(_dot(w0, w1, w2, n0, n1, n2), cos_a, sin_a)
        cos_pb = _cone_bound(-_dot(w0, w1, w2, s0, s1, s2), cb, sb)
        facing = 1.0 if two else _cone_bound(cos_pb, cos_a, sin_a)
        w = _cluster_weight_of(power, r, d2, horizon, facing)
        w = 0.0 if (horizon <= -1e-9) | (facing <= -1e-9) else w
        WL[c, q] = near if d <= r else w


@njit(cache=True, inline="always")
def _pick_lanes(PX, WL, k, n):
    """_pick_row's sums for a single cluster of k rows, whose weights from the points are in
    WL[:k, :n] and numbers u0 in PX[6, :n], across the points: their total into PX[7], how many
    running sums stay at or below the target into PX[8] (the row's index within the cluster)."""
    for q in range(n):
        PX[7, q] = 0.0
        PX[8, q] = 0.0
        PX[9, q] = 0.0
    for t in range(k):
        for q in range(n):
            PX[7, q] += WL[t, q]
    for t in range(k):
        for q in range(n):
            PX[9, q] += WL[t, q]
            PX[8, q] += 1.0 if PX[9, q] <= PX[6, q] * PX[7, q] else 0.0


@njit(cache=True, inline="always")
def emitter_rows(em, PX, WL, W, n):
    """emitter_row from each of the points PX[:, :n] (positions, normals, numbers u0 in row 6):
    the rows into PX[8, :n] (-1 where nothing can light the point), their probabilities into
    PX[7, :n]; the clusters' weights (with one cluster, the rows' and their sums) made across
    the points (_cluster_weight_lanes, _triangle_weight_lanes, _pick_lanes), the rest point by
    point (W: scratch for a cluster's rows). The same rows and probabilities as emitter_row."""
    C = len(em.start) - 1
    if C == 1 and not em.coarse:
        k = em.start[1]
        for t in range(k):
            _triangle_weight_lanes(em, t, PX, WL, n)
        _pick_lanes(PX, WL, k, n)
        for q in range(n):
            tt = PX[7, q]
            j = min(int(PX[8, q]), k - 1)
            wt = WL[j, q]
            ok = (tt > 0) & (wt > 0)
            PX[8, q] = float(j) if ok else -1.0
            PX[7, q] = wt / tt if ok else 0.0
        return
    if C > 1:
        for c in range(C):
            _cluster_weight_lanes(em, c, PX, WL, n)
    WT = WL.T
    for q in range(n):
        x0, x1, x2 = PX[0, q], PX[1, q], PX[2, q]
        n0, n1, n2 = PX[3, q], PX[4, q], PX[5, q]
        u0 = PX[6, q]
        cl, p_c = 0, 1.0
        if C > 1:
            total = 0.0
            for c in range(C):
                total += WL[c, q]
            cl, p_c, u0 = _pick_cluster(em, WT, q, total, u0)
        row, p_t = -1, 0.0
        if cl >= 0:
            lo, hi = em.start[cl], em.start[cl + 1]
            if em.coarse:
                row, p_t = _by_power(em, lo, hi, u0, x0, x1, x2, n0, n1, n2)
            else:
                tt = _triangle_weights(em, W, 0, lo, hi, x0, x1, x2, n0, n1, n2)
                row, p_t = _pick_row(W, 0, lo, hi, tt, u0)
        PX[8, q] = float(row)
        PX[7, q] = p_c * p_t if row >= 0 else 0.0


@njit(cache=True, inline="always")
def _on_solid(em, row, p, x0, x1, x2, om, a0, a1, a2, b0, b1, b2, cos_a, sin_a, ab, e0, e1, e2, u1, u2):
    """_on_row over the solid angle, from _arvo_setup's values."""
    w0, w1, w2 = _arvo_point(a0, a1, a2, b0, b1, b2, om, cos_a, sin_a, ab, e0, e1, e2, u1, u2)
    nf0, nf1, nf2 = em.nrm[row, 0], em.nrm[row, 1], em.nrm[row, 2]
    wn = _dot(w0, w1, w2, nf0, nf1, nf2)
    if abs(wn) < 1e-300:
        return -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    tpl = _dot(em.tri[row, 0, 0] - x0, em.tri[row, 0, 1] - x1, em.tri[row, 0, 2] - x2, nf0, nf1, nf2) / wn
    if tpl <= 0:
        return -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    return row, w0, w1, w2, tpl, -1.0, 0.0, 0.0, p / om


@njit(cache=True, inline="always")
def _on_area(em, row, p, x0, x1, x2, u1, u2):
    """_on_row over the area."""
    A0, A1, A2 = em.tri[row, 0, 0], em.tri[row, 0, 1], em.tri[row, 0, 2]
    B0, B1, B2 = em.tri[row, 1, 0], em.tri[row, 1, 1], em.tri[row, 1, 2]
    C0, C1, C2 = em.tri[row, 2, 0], em.tri[row, 2, 1], em.tri[row, 2, 2]
    su = _sqrt32(u1)
    g0, g1, g2 = 1.0 - su, su * (1.0 - u2), su * u2
    y0 = g0 * A0 + g1 * B0 + g2 * C0 - x0
    y1 = g0 * A1 + g1 * B1 + g2 * C1 - x1
    y2 = g0 * A2 + g1 * B2 + g2 * C2 - x2
    d2 = y0 * y0 + y1 * y1 + y2 * y2
    if d2 <= 0:
        return -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    dist = math.sqrt(d2)
    yn = abs(_dot(y0, y1, y2, em.nrm[row, 0], em.nrm[row, 1], em.nrm[row, 2]))  # distance x the emitter's cosine
    if yn <= 1e-12 * dist:
        return -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    # one division for the direction and the density d^2 / (area cos): r = 1 / (area yn dist)
    ayn = em.area[row] * yn
    r = 1.0 / (ayn * dist)
    ind = ayn * r  # 1 / dist
    return row, y0 * ind, y1 * ind, y2 * ind, dist, g0, g1, g2, p * d2 * d2 * r


@njit(cache=True, inline="always")
def _on_row(em, row, p, x0, x1, x2, om, a0, a1, a2, b0, b1, b2, c0, c1, c2, det, u1, u2, smin):
    """emitter_sample's point on emitter row, chosen with probability p, from x (_near_solid's
    om .. det from x: over its solid angle where near and at least smin, else over its area)."""
    if om >= smin:  # uniform over its solid angle
        cos_a, sin_a, ab, e0, e1, e2 = _arvo_setup(a0, a1, a2, b0, b1, b2, c0, c1, c2, det)
        return _on_solid(em, row, p, x0, x1, x2, om, a0, a1, a2, b0, b1, b2, cos_a, sin_a, ab, e0, e1, e2, u1, u2)
    return _on_area(em, row, p, x0, x1, x2, u1, u2)


@njit(cache=True, inline="always")
def emitter_row(em, W, i, x0, x1, x2, n0, n1, n2, u0):
    """emitter_sample's row from x (normal n) and its probability: a cluster by the clusters'
    weights, then within it a row by power (coarse) or by the rows' weights (W: scratch row
    i); (-1, 0) when nothing can light x."""
    cl, p_c = 0, 1.0
    if len(em.start) > 2:
        total = _cluster_weights(em, W, i, x0, x1, x2, n0, n1, n2)
        cl, p_c, u0 = _pick_cluster(em, W, i, total, u0)
        if cl < 0:
            return -1, 0.0
    lo, hi = em.start[cl], em.start[cl + 1]
    if em.coarse:
        row, p_t = _by_power(em, lo, hi, u0, x0, x1, x2, n0, n1, n2)
    else:
        tt = _triangle_weights(em, W, i, lo, hi, x0, x1, x2, n0, n1, n2)
        row, p_t = _pick_row(W, i, lo, hi, tt, u0)
    if row < 0:
        return -1, 0.0
    return row, p_c * p_t


@njit(cache=True, inline="always")
def emitter_point(em, row, p, x0, x1, x2, u1, u2):
    """emitter_sample's point on emitter row (chosen with probability p) from x: over its
    solid angle where near (_near_solid), else over its area (_on_row)."""
    om, a0, a1, a2, b0, b1, b2, c0, c1, c2, det = _near_solid(em, row, x0, x1, x2, False)
    return _on_row(em, row, p, x0, x1, x2, om, a0, a1, a2, b0, b1, b2, c0, c1, c2, det, u1, u2, SOLID_MIN)


@njit(cache=True, inline="always")
def emitter_sample(em, W, i, x0, x1, x2, n0, n1, n2, u0, u1, u2):
    """A point on the emitters from x (normal n): (row, direction (3), distance, barycentrics
    (3), pdf per solid angle); row -1 when nothing can light x. A point sampled over the
    triangle's solid angle comes without its barycentrics (-1, 0, 0: _barycentric at x +
    distance x direction gives them where a texture needs them). W (m, max(size, clusters)):
    scratch row i for the cluster weights, then the triangle weights. emitter_row, then
    emitter_point (the path kernel runs the two in passes of their own)."""
    row, p = emitter_row(em, W, i, x0, x1, x2, n0, n1, n2, u0)
    if row < 0:
        return -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    return emitter_point(em, row, p, x0, x1, x2, u1, u2)


@njit(cache=True, inline="always")
def _kept_row(em, x0, x1, x2, n0, n1, n2, u0, cache, point):
    """emitter_sample's row (and its probability) from the point numbered `point`, the weights
    kept in cache; row -1 when nothing can light x."""
    W = cache.w
    cl, p_c = 0, 1.0
    if len(em.start) > 2:
        if cache.key[0] != point:
            cache.key[0], cache.total[0] = point, _cluster_weights(em, W, 0, x0, x1, x2, n0, n1, n2)
        cl, p_c, u0 = _pick_cluster(em, W, 0, cache.total[0], u0)
        if cl < 0:
            return -1, 0.0
    lo, hi = em.start[cl], em.start[cl + 1]
    if em.coarse:  # by power (W's row 1 is not used)
        row, p_t = _by_power(em, lo, hi, u0, x0, x1, x2, n0, n1, n2)
        return row, p_c * p_t
    if cache.key[1] != point or cache.key[2] != cl:
        cache.key[1], cache.key[2] = point, cl
        cache.total[1] = _triangle_weights(em, W, 1, lo, hi, x0, x1, x2, n0, n1, n2)
    row, p_t = _pick_row(W, 1, lo, hi, cache.total[1], u0)
    return row, p_c * p_t


@njit(cache=True, inline="always")
def emitter_sample_kept(em, x0, x1, x2, n0, n1, n2, u0, u1, u2, cache, point, exact, EX, s):
    """emitter_sample from a point numbered `point` (> 0: the same x and n at every call with
    it; a texel point's paths at their first vertex), keeping in cache what depends on x and n
    alone (the weights, a near triangle's solid angle) for the next call from it: the same
    samples to the bit (coarse emitters keep their clusters' weights only). With exact, the
    row by the texel's exact weights EX[s] (exact_weights) instead, and on it a direction
    over its solid angle at any distance down to SOLID_MIN_EXACT (where by area its distance squared
    would vary across a small triangle as near as its size), about cosine-weighted: with the
    rows weighed exactly, what noise is left is the cosine at x across a row (_warp)."""
    if exact:
        row, p = _exact_pick(EX, s, em.k, u0)
    else:
        row, p = _kept_row(em, x0, x1, x2, n0, n1, n2, u0, cache, point)
    if row < 0:
        return -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if em.coarse and not exact:  # (no room kept per row)
        return emitter_point(em, row, p, x0, x1, x2, u1, u2)
    _kept_solid(em, row, x0, x1, x2, n0, n1, n2, cache, point, exact)
    ns = cache.solid
    om = ns[row, 0]
    if om < (SOLID_MIN_EXACT if exact else SOLID_MIN):
        return _on_area(em, row, p, x0, x1, x2, u1, u2)
    if exact:  # about cosine-weighted over the solid angle
        u1, u2, bil = _warp(u1, u2, ns[row, _KS_COS], ns[row, _KS_COS + 1], ns[row, _KS_COS + 2])
        p *= bil
    return _on_solid(em, row, p, x0, x1, x2, om, ns[row, 1], ns[row, 2], ns[row, 3], ns[row, 4], ns[row, 5],
                     ns[row, 6], ns[row, _KS_ARVO], ns[row, _KS_ARVO + 1], ns[row, _KS_ARVO + 2],
                     ns[row, _KS_ARVO + 3], ns[row, _KS_ARVO + 4], ns[row, _KS_ARVO + 5], u1, u2)


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def emitter_pdf(em, W, i, x0, x1, x2, n0, n1, n2, row, d0, d1, d2, dist):
    """The density per solid angle with which emitter_sample from x gives the point at
    direction d, distance dist, on emitter row (W, i: the same scratch row)."""
    cl = em.cluster[row]
    p_c = 1.0
    if len(em.start) > 2:
        total = _cluster_weights(em, W, i, x0, x1, x2, n0, n1, n2)
        if total <= 0:
            return 0.0
        p_c = W[i, cl] / total
    lo, hi = em.start[cl], em.start[cl + 1]
    if em.coarse:
        if _triangle_weight(em, row, x0, x1, x2, n0, n1, n2) <= 0:
            return 0.0
        p_t = em.power[row] / max(em.cum[hi] - em.cum[lo], 1e-300)
    else:
        tt = _triangle_weights(em, W, i, lo, hi, x0, x1, x2, n0, n1, n2)
        wt = W[i, row - lo]
        if tt <= 0 or wt <= 0:
            return 0.0
        p_t = wt / tt
    om = _near_solid(em, row, x0, x1, x2, False)[0]
    if om >= SOLID_MIN:
        return p_c * p_t / om
    cos_y = abs(_dot(d0, d1, d2, em.nrm[row, 0], em.nrm[row, 1], em.nrm[row, 2]))
    return p_c * p_t * dist * dist / max(em.area[row] * cos_y, 1e-300)


@njit(cache=True, inline="always")
def _edge_term(a0, a1, a2, b0, b1, b2, n0, n1, n2):
    """Lambert's term of the edge from a to b (vectors from x): the angle the edge subtends at
    x times the cosine between n and the normal of the plane through x, a and b."""
    c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    lc = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    if lc <= 0:
        return 0.0
    return atan2_upper(lc, _dot(a0, a1, a2, b0, b1, b2)) * _dot(n0, n1, n2, c0, c1, c2) / lc


@njit(cache=True, inline="always")
def _clipped_edge(p0, p1, p2, hp, q0, q1, q2, hq, n0, n1, n2):
    """The edge p -> q (heights hp, hq over x's tangent plane) clipped to x's upper side:
    (its Lambert term, 0 whole or gone / 1 it leaves / 2 it enters, where it crosses)."""
    if hp >= 0 and hq >= 0:
        return _edge_term(p0, p1, p2, q0, q1, q2, n0, n1, n2), 0, 0.0, 0.0, 0.0
    if hp < 0 and hq < 0:
        return 0.0, 0, 0.0, 0.0, 0.0
    s = hp / (hp - hq)
    z0, z1, z2 = p0 + s * (q0 - p0), p1 + s * (q1 - p1), p2 + s * (q2 - p2)
    if hp >= 0:
        return _edge_term(p0, p1, p2, z0, z1, z2, n0, n1, n2), 1, z0, z1, z2
    return _edge_term(z0, z1, z2, q0, q1, q2, n0, n1, n2), 2, z0, z1, z2


@njit(cache=True, inline="always")
def lambert(em, t, x0, x1, x2, n0, n1, n2):
    """The integral of the cosine at x (normal n) over the solid angle of emitter row t above
    x's horizon: Lambert's formula (half the sum over the edges of _edge_term) on the triangle
    clipped to x's upper side; pi x the form factor from x to it. 0 where x is behind a
    single-sided one."""
    A0, A1, A2 = em.tri[t, 0, 0] - x0, em.tri[t, 0, 1] - x1, em.tri[t, 0, 2] - x2
    if not em.two[t] and _dot(A0, A1, A2, em.nrm[t, 0], em.nrm[t, 1], em.nrm[t, 2]) >= 0:
        return 0.0  # x is behind it (or in its plane)
    B0, B1, B2 = em.tri[t, 1, 0] - x0, em.tri[t, 1, 1] - x1, em.tri[t, 1, 2] - x2
    C0, C1, C2 = em.tri[t, 2, 0] - x0, em.tri[t, 2, 1] - x1, em.tri[t, 2, 2] - x2
    ha, hb, hc = _dot(A0, A1, A2, n0, n1, n2), _dot(B0, B1, B2, n0, n1, n2), _dot(C0, C1, C2, n0, n1, n2)
    if ha <= 0 and hb <= 0 and hc <= 0:
        return 0.0
    t1, k1, y0, y1, y2 = _clipped_edge(A0, A1, A2, ha, B0, B1, B2, hb, n0, n1, n2)
    t2, k2, z0, z1, z2 = _clipped_edge(B0, B1, B2, hb, C0, C1, C2, hc, n0, n1, n2)
    t3, k3, w0, w1, w2 = _clipped_edge(C0, C1, C2, hc, A0, A1, A2, ha, n0, n1, n2)
    total = t1 + t2 + t3
    if k1 or k2 or k3:  # cut: one edge leaves x's upper side (k 1), another enters it (k 2)
        # the horizon's edge from where the triangle leaves to where it enters
        e0, e1, e2 = (y0, y1, y2) if k1 == 1 else ((z0, z1, z2) if k2 == 1 else (w0, w1, w2))
        f0, f1, f2 = (y0, y1, y2) if k1 == 2 else ((z0, z1, z2) if k2 == 2 else (w0, w1, w2))
        total += _edge_term(e0, e1, e2, f0, f1, f2, n0, n1, n2)
    return 0.5 * abs(total)


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def exact_weights(em, x0, x1, x2, n0, n1, n2, EX, s, floor):
    """The choice among all emitter rows from a reference point x (normal n) into EX[s, :k +
    1]: the running sum of each row's radiance x lambert, plus `floor` of their total spread
    evenly. From a texel's mean point, floor EXACT_FLOOR: every row keeps a chance, the
    texel's points see what x does not (evenly where x sees none). From the point itself,
    floor 0: a row whose lambert is 0 can give it nothing (no part of it in front of the point
    and above its horizon), and where all are 0 the total is 0 and the point takes no emitter
    sample (emitter_sample_kept). Once a reference, outside the path kernel's inlined code."""
    k = em.k
    acc = 0.0
    for t in range(k):
        w = em.rad[t] * lambert(em, t, x0, x1, x2, n0, n1, n2)
        EX[s, t + 1] = w
        acc += w
    even = acc * floor / k if acc > 0 else (1.0 if floor > 0 else 0.0)
    run = 0.0
    EX[s, 0] = 0.0
    for t in range(k):
        run += EX[s, t + 1] + even
        EX[s, t + 1] = run


@njit(cache=True, inline="always")
def _exact_pick(EX, s, k, u0):
    """(row, its probability) by the reference's exact weights EX[s] (a binary search in the
    running sum); row -1 where they are all 0."""
    if not EX[s, k] > 0:
        return -1, 0.0
    target = u0 * EX[s, k]
    a, b = 0, k - 1
    while a < b:
        mid = (a + b) // 2
        if EX[s, mid + 1] > target:
            b = mid
        else:
            a = mid + 1
    return a, (EX[s, a + 1] - EX[s, a]) / EX[s, k]


@njit(cache=True, inline="always")
def _kept_solid(em, row, x0, x1, x2, n0, n1, n2, cache, point, anywhere):
    """Emitter row's _near_solid from the point numbered `point` (normal n), kept in
    cache.solid (a point's samples are all exact ones or none), with _arvo_setup's values
    where it has a solid angle, and with anywhere (exact) the corner cosines (_corner_cosines)."""
    ns = cache.solid
    if cache.solid_key[row] != point:
        (ns[row, 0], ns[row, 1], ns[row, 2], ns[row, 3], ns[row, 4], ns[row, 5], ns[row, 6], ns[row, 7], ns[row, 8],
         ns[row, 9], ns[row, 10]) = _near_solid(em, row, x0, x1, x2, anywhere)
        if ns[row, 0] > 0:
            (ns[row, _KS_ARVO], ns[row, _KS_ARVO + 1], ns[row, _KS_ARVO + 2], ns[row, _KS_ARVO + 3],
             ns[row, _KS_ARVO + 4], ns[row, _KS_ARVO + 5]) = _arvo_setup(
                ns[row, 1], ns[row, 2], ns[row, 3], ns[row, 4], ns[row, 5], ns[row, 6], ns[row, 7], ns[row, 8],
                ns[row, 9], ns[row, 10])
            if anywhere:
                ns[row, _KS_COS], ns[row, _KS_COS + 1], ns[row, _KS_COS + 2] = _corner_cosines(ns, row, n0, n1, n2)
        cache.solid_key[row] = point


@njit(cache=True, inline="always")
def exact_pdf(em, x0, x1, x2, n0, n1, n2, row, d0, d1, d2, dist, EX, s, cache, point):
    """The density per solid angle with which emitter_sample_kept with exact gives the point at
    direction d, distance dist, on emitter row."""
    if not EX[s, em.k] > 0:
        return 0.0
    p_t = (EX[s, row + 1] - EX[s, row]) / EX[s, em.k]
    _kept_solid(em, row, x0, x1, x2, n0, n1, n2, cache, point, True)
    ns = cache.solid
    om = ns[row, 0]
    if om >= SOLID_MIN_EXACT:
        v1, v2 = _unwarp(ns[row, 1], ns[row, 2], ns[row, 3], ns[row, 4], ns[row, 5], ns[row, 6], ns[row, 7],
                         ns[row, 8], ns[row, 9], om, d0, d1, d2)
        return p_t * _bilinear(v1, v2, ns[row, _KS_COS], ns[row, _KS_COS + 1], ns[row, _KS_COS + 2]) / om
    cos_y = abs(_dot(d0, d1, d2, em.nrm[row, 0], em.nrm[row, 1], em.nrm[row, 2]))
    return p_t * dist * dist / max(em.area[row] * cos_y, 1e-300)


@njit(cache=True, inline="always")
def _barycentric(tri, row, y0, y1, y2):
    A0, A1, A2 = tri[row, 0, 0], tri[row, 0, 1], tri[row, 0, 2]
    e10, e11, e12 = tri[row, 1, 0] - A0, tri[row, 1, 1] - A1, tri[row, 1, 2] - A2
    e20, e21, e22 = tri[row, 2, 0] - A0, tri[row, 2, 1] - A1, tri[row, 2, 2] - A2
    p0, p1, p2 = y0 - A0, y1 - A1, y2 - A2
    d11 = _dot(e10, e11, e12, e10, e11, e12)
    d12 = _dot(e10, e11, e12, e20, e21, e22)
    d22 = _dot(e20, e21, e22, e20, e21, e22)
    q1 = _dot(p0, p1, p2, e10, e11, e12)
    q2 = _dot(p0, p1, p2, e20, e21, e22)
    den = d11 * d22 - d12 * d12
    if abs(den) < 1e-300:
        return 1.0 / 3, 1.0 / 3, 1.0 / 3
    b1 = min(max((d22 * q1 - d12 * q2) / den, 0.0), 1.0)
    b2 = min(max((d11 * q2 - d12 * q1) / den, 0.0), 1.0)
    b0 = max(1.0 - b1 - b2, 0.0)
    s = b0 + b1 + b2
    return b0 / s, b1 / s, b2 / s


# -- materials and the sky -------------------------------------------------------------------------------

@njit(cache=True, inline="always")
def _texel(sh, tex, u, v):
    """Bilinear lookup (repeat) in texture tex at (u, v), v up (sampling.sample_bilinear)."""
    W = sh.tex_w[tex]
    H = sh.tex_h[tex]
    off = sh.tex_off[tex]
    u = u - math.floor(u)
    v = 1.0 - v
    v = v - math.floor(v)
    x = u * W - 0.5
    y = v * H - 0.5
    x0 = math.floor(x)
    y0 = math.floor(y)
    fx = x - x0
    fy = y - y0
    i0 = int(x0)
    j0 = int(y0)
    c0 = W - 1 if i0 < 0 else i0
    c1 = 0 if i0 + 1 >= W else i0 + 1
    ra = H - 1 if j0 < 0 else j0
    rb = 0 if j0 + 1 >= H else j0 + 1
    f = sh.tex_flat
    out0 = ((f[off + ra * W + c0, 0] * (1 - fx) + f[off + ra * W + c1, 0] * fx) * (1 - fy)
            + (f[off + rb * W + c0, 0] * (1 - fx) + f[off + rb * W + c1, 0] * fx) * fy)
    out1 = ((f[off + ra * W + c0, 1] * (1 - fx) + f[off + ra * W + c1, 1] * fx) * (1 - fy)
            + (f[off + rb * W + c0, 1] * (1 - fx) + f[off + rb * W + c1, 1] * fx) * fy)
    out2 = ((f[off + ra * W + c0, 2] * (1 - fx) + f[off + ra * W + c1, 2] * fx) * (1 - fy)
            + (f[off + rb * W + c0, 2] * (1 - fx) + f[off + rb * W + c1, 2] * fx) * fy)
    return out0, out1, out2


@njit(cache=True, inline="always")
def _face_uv(geo, sh, f, g0, g1, g2):
    a, b, c = geo.F[f, 0], geo.F[f, 1], geo.F[f, 2]
    return (g0 * sh.uv[a, 0] + g1 * sh.uv[b, 0] + g2 * sh.uv[c, 0],
            g0 * sh.uv[a, 1] + g1 * sh.uv[b, 1] + g2 * sh.uv[c, 1])


@njit(cache=True, inline="always")
def _times_texture(geo, sh, f, t, r, g, b, g0, g1, g2):
    """A factor (r, g, b) times texture t (-1: none) at barycentrics g of face f."""
    if t >= 0:
        u, v = _face_uv(geo, sh, f, g0, g1, g2)
        t0, t1, t2 = _texel(sh, t, u, v)
        r, g, b = r * t0, g * t1, b * t2
    return r, g, b


@njit(cache=True, inline="always")
def _factor_texture(geo, sh, f, g0, g1, g2, factors, textures):
    """A material channel at a point of face f: its factor (per material) x its texture, if any."""
    m = sh.material[f]
    return _times_texture(geo, sh, f, textures[m], factors[m, 0], factors[m, 1], factors[m, 2], g0, g1, g2)


@njit(cache=True, inline="always")
def albedo(geo, sh, f, g0, g1, g2):
    """The linear albedo (base colour, factor x texture, clamped to 0..1) at a point of face f."""
    r, g, b = _factor_texture(geo, sh, f, g0, g1, g2, sh.albedo, sh.color_tex)
    return min(max(r, 0.0), 1.0), min(max(g, 0.0), 1.0), min(max(b, 0.0), 1.0)


@njit(cache=True, inline="always")
def emitted(em, geo, sh, row, g0, g1, g2):
    """The linear emitted radiance (factor x strength x texture) at barycentrics g of emitter
    row `row` (Emitters keeps each row's factor and texture: no lookup of its face's material)."""
    return _times_texture(geo, sh, em.faces[row], em.etex[row], em.fac[row, 0], em.fac[row, 1], em.fac[row, 2],
                          g0, g1, g2)


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def sky_radiance(sky, d0, d1, d2):
    if sky.mode == 0:
        return 0.0, 0.0, 0.0
    if sky.mode == 1:
        return sky.color[0], sky.color[1], sky.color[2]
    d = (d0, d1, d2)
    a0, a1, a2 = abs(d0), abs(d1), abs(d2)
    major = 0 if (a0 >= a1 and a0 >= a2) else (1 if a1 >= a2 else 2)
    pos = d[major] > 0
    face = major * 2 + (0 if pos else 1)
    ax = _FACE_AXES[face]
    mg = abs(d[major])
    sc = ax[3] * d[ax[2]] / mg
    tc = ax[5] * d[ax[4]] / mg
    img = sky.cube[face]
    h, w = img.shape[0], img.shape[1]
    # s right, t down the face image; clamped at the face's edges (preview.shade.cube_lookup)
    x = min(max((sc + 1) / 2, 0.5 / w), 1 - 0.5 / w) * w - 0.5
    y = min(max((tc + 1) / 2, 0.5 / w), 1 - 0.5 / w) * h - 0.5
    x0 = int(math.floor(x))
    y0 = int(math.floor(y))
    fx = x - x0
    fy = y - y0
    x1 = min(x0 + 1, w - 1)
    y1 = min(y0 + 1, h - 1)
    w00, w01, w10, w11 = (1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy
    return (img[y0, x0, 0] * w00 + img[y0, x1, 0] * w01 + img[y1, x0, 0] * w10 + img[y1, x1, 0] * w11,
            img[y0, x0, 1] * w00 + img[y0, x1, 1] * w01 + img[y1, x0, 1] * w10 + img[y1, x1, 1] * w11,
            img[y0, x0, 2] * w00 + img[y0, x1, 2] * w01 + img[y1, x0, 2] * w10 + img[y1, x1, 2] * w11)


# -- arrays without reference counts ------------------------------------------------------------------

@intrinsic
def _borrowed(typingctx, arr):
    """The same array (data, shape, strides) without its reference count: numba counts every
    array a compiled helper takes (an atomic add and subtract, which the two cores' caches pass
    back and forth), a borrowed one it does not. Valid while the original lives."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, sig, args):
        src = make_array(arr)(context, builder, value=args[0])
        out = make_array(arr)(context, builder)
        out.meminfo = cgutils.get_null_value(out.meminfo.type)
        out.parent = cgutils.get_null_value(out.parent.type)
        out.nitems = src.nitems
        out.itemsize = src.itemsize
        out.data = src.data
        out.shape = src.shape
        out.strides = src.strides
        return out._getvalue()

    return arr(arr), codegen


@intrinsic
def _take(typingctx, counter):
    """counter[0]'s value, and counter[0] + 1 in its place, in one atomic step: the threads
    share out tasks by it, each taking the next as it finishes one (a thread the machine slows
    takes fewer; tasks dealt out in advance leave the other idle at the end)."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64):
        return None

    def codegen(context, builder, sig, args):
        ary = make_array(counter)(context, builder, value=args[0])
        return builder.atomic_rmw("add", ary.data, context.get_constant(types.int64, 1), "monotonic")

    return types.int64(counter), codegen


@njit(cache=True)
def _borrow_all(geo, sh, lights, em, sky):
    """The kernel's tables with borrowed arrays (_borrowed)."""
    b = _borrowed
    geo = Geometry(b(geo.V), b(geo.F), b(geo.VN), b(geo.FN), b(geo.flat), b(geo.two_sided), b(geo.emits),
                   b(geo.row), b(geo.center), geo.inv_scale, geo.offset)
    sh = Shading(b(sh.material), b(sh.albedo), b(sh.emission), b(sh.color_tex), b(sh.emission_tex), b(sh.tex_flat),
                 b(sh.tex_off), b(sh.tex_w), b(sh.tex_h), b(sh.uv))
    lights = Lights(b(lights.kind), b(lights.pos), b(lights.dir), b(lights.col), b(lights.cos_out), b(lights.cos_in),
                    lights.far)
    em = Emitters(em.k, b(em.faces), b(em.tri), b(em.nrm), b(em.area), b(em.rad), b(em.two), b(em.power), b(em.start),
                  b(em.centre), b(em.radius), b(em.axis), b(em.cos_b), b(em.sin_b), b(em.c_power), b(em.c_two),
                  b(em.cluster), em.coarse, em.size, b(em.cum), b(em.edge2), b(em.cen), b(em.fac), b(em.etex))
    sky = Sky(sky.mode, b(sky.color), b(sky.cube))
    return geo, sh, lights, em, sky


# -- the kernels ------------------------------------------------------------------------------------------------

@njit(cache=True, inline="always")
def _map_bilinear(img, ok, u, v):
    """Bilinear lookup in a light map img (res, res, 3) at (u, v), v up, clamped at its edges
    (the map is padded around its charts): (readable, r, g, b); not readable where a texel it
    takes is not ok (ok (res, res) uint8: a texel some of whose points were inside something or
    cut off, which holds only one side of what it covers)."""
    H, W = img.shape[0], img.shape[1]
    x = min(max(u * W - 0.5, 0.0), W - 1.0)
    y = min(max((1.0 - v) * H - 0.5, 0.0), H - 1.0)
    i0 = min(int(x), W - 1)
    j0 = min(int(y), H - 1)
    i1 = min(i0 + 1, W - 1)
    j1 = min(j0 + 1, H - 1)
    fx = x - i0
    fy = y - j0
    if not (ok[j0, i0] and ok[j0, i1] and ok[j1, i0] and ok[j1, i1]):
        return False, 0.0, 0.0, 0.0
    w00, w01, w10, w11 = (1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy
    out0 = img[j0, i0, 0] * w00 + img[j0, i1, 0] * w01 + img[j1, i0, 0] * w10 + img[j1, i1, 0] * w11
    out1 = img[j0, i0, 1] * w00 + img[j0, i1, 1] * w01 + img[j1, i0, 1] * w10 + img[j1, i1, 1] * w11
    out2 = img[j0, i0, 2] * w00 + img[j0, i1, 2] * w01 + img[j1, i0, 2] * w10 + img[j1, i1, 2] * w11
    return True, out0, out1, out2


@njit(cache=True, inline="always")
def _local(geo, x0, x1, x2, n0, n1, n2):
    s = geo.inv_scale
    o = geo.offset
    return ((x0 - geo.center[0]) * s + o * n0, (x1 - geo.center[1]) * s + o * n1,
            (x2 - geo.center[2]) * s + o * n2)


_RAY_WORDS = 32  # an RTCRayHit (ray 12 words, hit 9 or 10) rounded up, within a 16-byte aligned slice
_INVALID = np.uint32(0xFFFFFFFF)  # RTC_INVALID_GEOMETRY_ID


@njit(cache=True, inline="always")
def _set_ray(b, bi, o0, o1, o2, d0, d1, d2, tfar):
    """The RTCRay at the start of b (float32 words; bi the same words as uint32)."""
    b[0], b[1], b[2], b[3] = o0, o1, o2, 0.0
    b[4], b[5], b[6], b[7] = d0, d1, d2, 0.0
    b[8] = tfar
    bi[9], bi[10], bi[11] = _INVALID, 0, 0  # mask: every geometry; id; flags


@njit(cache=True, inline="always")
def _ray_buffer(words):
    """The RTCRayHit in words ((_RAY_WORDS + 4,) float32, owned by the caller and outliving the
    use): (its float32 words, the same as uint32, its address), 16-byte aligned."""
    align = ((16 - words.ctypes.data % 16) % 16) // 4
    b = _borrowed(words[align:align + _RAY_WORDS])
    return b, _borrowed(b.view(np.uint32)), b.ctypes.data


@njit(cache=True, inline="always")
def _occluded(b, bi, ptr, scene, occluded1, o0, o1, o2, d0, d1, d2, tfar):
    """Whether something is in the way of the ray from o along d, tfar long (rtcOccluded1)."""
    _set_ray(b, bi, o0, o1, o2, d0, d1, d2, tfar)
    occluded1(scene, ptr, 0)
    return b[8] < 0  # Embree sets tfar to -inf when something is in the way


@njit(cache=True, inline="always")
def _intersect(b, bi, ptr, scene, intersect1, o0, o1, o2, d0, d1, d2, tfar):
    """The triangle the ray from o along d, tfar long, hits first, -1 for none (rtcIntersect1;
    its u, v left in b[15], b[16])."""
    _set_ray(b, bi, o0, o1, o2, d0, d1, d2, tfar)
    bi[17], bi[18], bi[19] = _INVALID, _INVALID, _INVALID  # primID, geomID, instID
    intersect1(scene, ptr, 0)
    return np.int64(bi[17]) if bi[18] != _INVALID else -1


# an RTCRayHitK (K lanes, 8 or 16: NativeScene.lanes): each field K 32-bit words in a row (the
# ray's twelve, then the hit's Ng, u, v, primID, geomID, instID, instPrimID), aligned to 4K
# bytes, then the K lanes' valid mask; the fields' places in units of K words
_F_TFAR, _F_MASK, _F_U, _F_V, _F_PRIM, _F_GEOM, _F_INST = 8, 9, 15, 16, 17, 18, 19
_FIELDS = 21
_MOST_LANES = 16
_PACKET_WORDS = _FIELDS * _MOST_LANES + _MOST_LANES + 16  # the widest packet, its mask, its alignment
_VALID = -1  # a lane to trace


@njit(cache=True, inline="always")
def _packet_buffer(words, L):
    """The RTCRayHitK of L lanes and its valid mask in words ((_PACKET_WORDS,) float32,
    zeroed, owned by the caller and outliving the use): (its float32 words, the same as
    uint32, its address, the mask (L,) int32, its address), both aligned to 4L bytes. The
    words Embree only reads, or writes only with the same value, are set here once: tnear and
    time 0, mask every geometry, id and flags 0, instID none (a triangle of the scene itself)."""
    align = ((4 * L - words.ctypes.data % (4 * L)) % (4 * L)) // 4
    b = _borrowed(words[align:align + _FIELDS * L])
    bi = _borrowed(b.view(np.uint32))
    for k in range(L):
        b[3 * L + k], b[7 * L + k] = 0.0, 0.0
        bi[_F_MASK * L + k], bi[(_F_MASK + 1) * L + k], bi[(_F_MASK + 2) * L + k] = _INVALID, 0, 0
        bi[_F_INST * L + k] = _INVALID
    v = _borrowed(words[align + _FIELDS * L:align + (_FIELDS + 1) * L].view(np.int32))
    return b, bi, b.ctypes.data, v, v.ctypes.data


@njit(cache=True, inline="always")
def _set_lane(b, L, k, o0, o1, o2, d0, d1, d2, tfar):
    """Lane k of the RTCRayK (L lanes) at the start of b: its origin, direction and length (the
    rest _packet_buffer set)."""
    b[k], b[L + k], b[2 * L + k] = o0, o1, o2
    b[4 * L + k], b[5 * L + k], b[6 * L + k] = d0, d1, d2
    b[_F_TFAR * L + k] = tfar


@njit(cache=True, inline="always")
def _cast_packet(n, L, scene, entry, pptr, valid, vptr):
    """The packet (L lanes) at pptr's first n lanes through entry (rtcIntersectK or
    rtcOccludedK)."""
    for k in range(L):
        valid[k] = _VALID if k < n else 0
    entry(vptr, scene, pptr, 0)


@njit(cache=True, inline="always")
def _lane_blocked(b, L, k):
    """Whether something was in the way of lane k after rtcOccludedK (it sets tfar to -inf)."""
    return b[_F_TFAR * L + k] < 0


@njit(cache=True, inline="always")
def _lane_hit(b, bi, L, k):
    """The triangle lane k of the RTCRayHitK hit after rtcIntersectK, -1 for none."""
    return np.int64(bi[_F_PRIM * L + k]) if bi[_F_GEOM * L + k] != _INVALID else -1


@njit(cache=True, inline="always")
def _set_lane_hit(bi, L, k):
    """Lane k's hit to none before rtcIntersectK (its primID is read only where geomID is set)."""
    bi[_F_GEOM * L + k] = _INVALID


@njit(cache=True, inline="always")
def _reach(geo, dist):
    """The length in the local frame of a shadow ray to just short of dist (mesh units) from an
    offset origin, 0 where that leaves none."""
    reach = max(dist * geo.inv_scale * (1.0 - 1e-4) - 2 * geo.offset, 0.0)
    return reach if np.float32(reach) > 0 else 0.0


@njit(cache=True, inline="always")
def _shadow(b, bi, ptr, scene, occluded1, geo, o0, o1, o2, d0, d1, d2, dist):
    """A shadow ray from the local origin o along d to just short of dist (mesh units): (rays
    cast 0 or 1, free). Nothing is cast where that leaves no length (free False)."""
    reach = _reach(geo, dist)
    if reach <= 0:
        return 0, False
    return 1, not _occluded(b, bi, ptr, scene, occluded1, o0, o1, o2, d0, d1, d2, reach)


@njit(cache=True, parallel=True, error_model="numpy")
def cast_rays(O, D, T, scene, intersect1, occluded1, intersectk, occludedk, occluded, lanes, out, workers):
    """Rays cast through Embree's own entry points, one worker per thread, as the tracer
    casts its own: one at a time (lanes 0), or in packets of `lanes` (8 or 16: the rays i ..
    i + lanes - 1 of a run; intersectk and occludedk rtcIntersectK and rtcOccludedK). O, D (n, 3)
    float32 origins and directions in the scene's local frame, T (n,) float32 lengths; out (n,)
    int32 the triangle each hits (-1 none), or with occluded whether something is in the way
    (1) or not (0). Embree's rate with nothing around each call but the rays'
    bytes: what samples/bench_lightmap.py measures the tracer's rays against."""
    n = len(O)
    counter = np.zeros(1, np.int64)
    for w in prange(workers):
        words = np.zeros(_RAY_WORDS + 4, np.float32)
        b, bi, ptr = _ray_buffer(words)
        pwords = np.zeros(_PACKET_WORDS, np.float32)
        L = max(lanes, 1)
        pb, pbi, pptr, valid, vptr = _packet_buffer(pwords, L)
        while True:  # runs of _RUN rays, each thread taking the next as it finishes one (_take)
            start = _take(counter) * _RUN
            if start >= n:
                break
            end = min(start + _RUN, n)
            if not lanes:
                for i in range(start, end):
                    o0, o1, o2, d0, d1, d2 = O[i, 0], O[i, 1], O[i, 2], D[i, 0], D[i, 1], D[i, 2]
                    if occluded:
                        out[i] = _occluded(b, bi, ptr, scene, occluded1, o0, o1, o2, d0, d1, d2, T[i])
                    else:
                        out[i] = _intersect(b, bi, ptr, scene, intersect1, o0, o1, o2, d0, d1, d2, T[i])
                continue
            for i0 in range(start, end, L):
                m = min(L, end - i0)
                for k in range(m):
                    i = i0 + k
                    _set_lane(pb, L, k, O[i, 0], O[i, 1], O[i, 2], D[i, 0], D[i, 1], D[i, 2], T[i])
                    _set_lane_hit(pbi, L, k)
                if occluded:
                    _cast_packet(m, L, scene, occludedk, pptr, valid, vptr)
                    for k in range(m):
                        out[i0 + k] = _lane_blocked(pb, L, k)
                else:
                    _cast_packet(m, L, scene, intersectk, pptr, valid, vptr)
                    for k in range(m):
                        out[i0 + k] = _lane_hit(pb, pbi, L, k)


_RUN = 512  # rays a thread takes at a time in cast_rays (a multiple of the packets' lanes)

# -- the kernels: a task's paths one vertex at a time ----------------------------------------------

# columns of a task's path state (a float64 row per path)
# (_U: the first vertex's five numbers, made once per point; _G, _PN: the emitter sample's
# barycentrics and density; _Q: its point's two numbers)
_X, _N, _NG, _B, _E, _O, _W, _DE, _C, _D, _CP, _HU, _HV = 0, 3, 6, 9, 12, 15, 18, 21, 22, 25, 28, 29, 30
_U, _G, _PN, _Q = 31, 36, 39, 40
_FLOATS = 42
# and its integers: the point, the path's number in its texel, whether the emitter sample is
# to be tested, the bounce's outcome (face hit, -1 the sky, -2 not cast), inside, the seed of
# the path's stream (its 64 bits), its texel's row of exact emitter weights in the task, the
# emitter sample's row
_I, _J, _CAND, _HIT, _IN, _ST, _SL, _ROW = 0, 1, 2, 3, 4, 5, 6, 7
_INTS = 8


@njit(cache=True, parallel=True, error_model="numpy")
def trace_paths(X0, N0, NG0, key, XR, NR, RK, exact, floor, j0, count, bounds, seed, ld, bounces, roulette,
                max_depth, geo, sh, lights, em, sky, scene, intersect1, occluded1, intersectk, occludedk, lanes,
                gather, GE, GOK, GUV, GNEAR, S, SQ, inside, rays, workers):
    """count[i] paths from every point i (module docstring), their rays cast by Embree
    (intersect1, occluded1: rtcIntersect1 and rtcOccluded1 on the RTCScene `scene`; with
    lanes 8 or 16, intersectk and occludedk: rtcIntersectK and rtcOccludedK, packets of that
    many rays), summed per point.

    X0, N0, NG0 (m, 3) the points, their shading and geometric normals (on the side the paths
    leave); key (m,) the texel; point i's paths are the texel's paths j0[i] .. j0[i] + count[i]
    - 1; with exact, the first vertex chooses among the emitter rows by exact_weights from the
    reference point XR (m, 3), normal NR (m, 3) the point shares with all those of its
    reference key RK (m,) (the point itself, floor 0, or its texel, floor EXACT_FLOOR), made
    once for a task's run of points of one RK. bounds (tasks + 1,) the first point of
    each parallel task. With gather, a first bounce
    that lands on a surface's front farther than GNEAR[face] ends there with the albedo times
    the first pass's light map GE (res, res, 3) at the landing point's light-map UV (GUV (F, 3,
    2) each face's corners) where the texels read are whole (GOK (res, res) uint8): a final
    gather. Writes per point S (m, 3) the sum of its paths' estimates, SQ (m,) the sum of their
    luminances' squares, inside (m,) how many of them left through the back of a single-sided
    surface at the first bounce; rays (tasks, 2) the shadow rays and the bounce rays each task
    cast. workers: the threads' number (numba.get_num_threads())."""
    width = max(1 if em.coarse else em.size, len(em.start) - 1)
    wl_rows = max(len(em.start) - 1, em.k if len(em.start) == 2 and not em.coarse else 1, 1)
    tasks = len(bounds) - 1
    most = 1
    runs = 1
    for task in range(tasks):
        most = max(most, _paths_of(count, bounds[task], bounds[task + 1]))
        runs = max(runs, _runs_of(RK, bounds[task], bounds[task + 1]))
    # one worker per thread, each taking the next task as it finishes one (_take), with its own
    # state, ray buffer and scratch for the call: made once, not per task (a task's state, ~64 KB,
    # allocated and freed each time costs the page faults of a heap that grows and shrinks, ~10 %
    # of the trace). The worker's arrays are owned by it (the task borrows them). Which thread
    # traces a task changes nothing in its numbers.
    counter = np.zeros(1, np.int64)
    for w in prange(workers):
        F = np.empty((most, _FLOATS))
        I = np.empty((most, _INTS), np.int64)
        act = np.empty(most, np.int64)
        words = np.zeros(_RAY_WORDS + 4, np.float32)
        pwords = np.zeros((2, _PACKET_WORDS), np.float32)
        slots = np.zeros(2 * _MOST_LANES, np.int64)
        scratch = np.empty((1, width))
        PX = np.empty((_LANE_ROWS, most))
        WL = np.empty((wl_rows, most))
        BD = np.empty((3, most))
        cache = new_cache(em, exact)
        EX = np.empty((runs, em.k + 1) if exact else (1, 1))
        while True:
            task = _take(counter)
            if task >= tasks:
                break
            lo, hi = bounds[task], bounds[task + 1]
            n = _paths_of(count, lo, hi)
            rays[task, 0], rays[task, 1] = _trace_task(lo, hi, X0, N0, NG0, key, XR, NR, RK, exact, floor, j0, count,
                                                       seed, ld, bounces, roulette, max_depth, geo, sh, lights, em, sky,
                                                       scene, intersect1, occluded1, intersectk, occludedk, lanes,
                                                       gather, GE, GOK, GUV, GNEAR, S, SQ, inside, F[:n], I[:n],
                                                       act[:n], words, pwords, slots, scratch, PX, WL, BD, cache,
                                                       EX)


@njit(cache=True, inline="always")
def _paths_of(count, lo, hi):
    n = 0
    for i in range(lo, hi):
        n += count[i]
    return n


@njit(cache=True, inline="always")
def _runs_of(key, lo, hi):
    """The runs of one key among points lo..hi-1."""
    n = 0
    for i in range(lo, hi):
        n += i == lo or key[i] != key[i - 1]
    return n


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _trace_task(lo, hi, X0, N0, NG0, key, XR, NR, RK, exact, floor, j0, count, seed, ld, bounces, roulette,
                max_depth, geo, sh, lights, em, sky, scene, intersect1, occluded1, intersectk, occludedk, lanes,
                gather, GE, GOK, GUV, GNEAR, S, SQ, inside, F, I, act, words, pwords, slots, scratch, PX, WL, BD,
                cache, EX):
    """trace_paths for points lo..hi-1 in one thread (a separate function: numba compiles the
    parallel loop around it quickly). Its paths go one vertex at a time, all of them, in
    passes: the emitter sample (at a later vertex two: the rows of all the paths at once,
    _emitter_rows, then each path's point on its row), the bounces' directions (_bounces),
    the rest of the samples' arithmetic (the light the emitter sample brings), the rays, the
    hits; each pass a loop whose iterations are independent, which the processor
    overlaps (a path's own chain of square roots, divisions and branches, followed alone, leaves
    it waiting most of the time; the shorter each pass's chain, the more of the next path's it
    overlaps). F (n, _FLOATS), I (n, _INTS), act (n,) the paths' state; words
    (_RAY_WORDS + 4,) float32 the ray's buffer; pwords (2, _PACKET_WORDS) float32
    the shadow and the bounce packets, slots (2 x _MOST_LANES,) their lanes' paths; scratch (1, width) the
    emitters' weights; PX (_LANE_ROWS, n), WL (clusters or rows, n) the rows' lanes
    (emitter_rows); BD (3, n) the bounces' directions (_bounces); cache (Cache) what the first
    vertex keeps of a point; EX (runs, k + 1) with exact, each run of one key's exact_weights.
    Returns the shadow rays and the bounce rays cast.

    The arrays are borrowed (_borrowed) from the arguments, which outlive the call: numba
    frees a local array after its last use, not at the function's end."""
    b, bi, ptr = _ray_buffer(words)
    L = max(lanes, 1)
    sb, _, sptr, valid, vptr = _packet_buffer(pwords[0], L)
    bb, bbi, bptr, _, _ = _packet_buffer(pwords[1], L)  # (the shadow packet's mask serves both)
    slots = _borrowed(slots)
    W = _borrowed(scratch)
    PX, WL, BD = _borrowed(PX), _borrowed(WL), _borrowed(BD)
    EX = _borrowed(EX)
    F, I, act, key, ld, RK = _borrowed(F), _borrowed(I), _borrowed(act), _borrowed(key), _borrowed(ld), _borrowed(RK)
    geo, sh, lights, em, sky = _borrow_all(geo, sh, lights, em, sky)
    GE, GOK, GUV, GNEAR = _borrowed(GE), _borrowed(GOK), _borrowed(GUV), _borrowed(GNEAR)
    cache = Cache(_borrowed(cache.key), _borrowed(cache.total), _borrowed(cache.w), _borrowed(cache.solid),
                  _borrowed(cache.solid_key))
    p = 0
    last = -1
    run = -1
    h0 = h1 = h2 = h3 = h4 = 0.0
    for i in range(lo, hi):
        # the texel's shift of the low-discrepancy numbers (the same for all its points, which
        # come one after another), the exact emitter weights of the point's reference
        ki = key[i]
        if i == lo or ki != last:
            h0, h1, h2 = hash3(ki, seed, 0), hash3(ki, seed, 1), hash3(ki, seed, 2)
            h3, h4 = hash3(ki, seed, 3), hash3(ki, seed, 4)
            last = ki
        if i == lo or RK[i] != RK[i - 1]:
            run += 1
            if exact:
                exact_weights(em, XR[i, 0], XR[i, 1], XR[i, 2], NR[i, 0], NR[i, 1], NR[i, 2], EX, run, floor)
        for j in range(j0[i], j0[i] + count[i]):
            F[p, _U], F[p, _U + 1], F[p, _U + 2] = _frac(ld[j, 0] + h0), _frac(ld[j, 1] + h1), _frac(ld[j, 2] + h2)
            F[p, _U + 3], F[p, _U + 4] = _frac(ld[j, 3] + h3), _frac(ld[j, 4] + h4)
            for k in range(3):
                F[p, _X + k] = X0[i, k]
                F[p, _N + k] = N0[i, k]
                F[p, _NG + k] = NG0[i, k]
                F[p, _B + k] = 1.0
                F[p, _E + k] = 0.0
            I[p, _I], I[p, _J], I[p, _IN], I[p, _SL] = i, j, 0, run
            I[p, _ST] = np.int64(_hash64(ki, j, seed * 64 + 63))  # the path's stream (its bits)
            act[p] = p
            p += 1
    live = p
    shadow = 0
    bounce = 0
    for vertex in range(max_depth):
        if live == 0:
            break
        if em.k > 0 and vertex == 0:
            for q in range(live):
                _first_emitter_point(act[q], F, I, em, cache, exact, EX)
        elif em.k > 0:
            _emitter_rows(act, live, vertex, F, I, em, W, PX, WL)
            for q in range(live):
                _emitter_point(act[q], q, F, I, em, PX)
        _bounces(act, live, vertex, F, I, PX, BD)
        for q in range(live):
            _sample(act[q], q, F, I, geo, sh, em, BD)
        if lanes:
            s_q, b_q = _rays_packed(act, live, F, I, geo, lights, scene, occluded1, intersectk, occludedk, L, b, bi,
                                    ptr, sb, sptr, bb, bbi, bptr, valid, vptr, slots)
            shadow += s_q
            bounce += b_q
        else:
            for q in range(live):
                s_q, b_q = _rays(act[q], F, I, geo, lights, scene, intersect1, occluded1, b, bi, ptr)
                shadow += s_q
                bounce += b_q
        kept = 0
        for q in range(live):
            if _hit(act[q], vertex, F, I, key, seed, bounces, roulette, geo, sh, em, sky, gather, GE, GOK, GUV,
                    GNEAR, b, W, cache, exact, EX):
                act[kept] = act[q]
                kept += 1
        live = kept
    # each point's sums, its paths in order
    for q in range(p):
        i = I[q, _I]
        e0, e1, e2 = F[q, _E], F[q, _E + 1], F[q, _E + 2]
        S[i, 0] += e0
        S[i, 1] += e1
        S[i, 2] += e2
        lum = 0.2126 * e0 + 0.7152 * e1 + 0.0722 * e2
        SQ[i] += lum * lum
        inside[i] += I[q, _IN]
    return shadow, bounce


@njit(cache=True, inline="always")
def _first_emitter_point(p, F, I, em, cache, exact, EX):
    """Path p's point on the emitters at its first vertex (emitter_sample_kept, from its
    texel's point): its row in I[p, _ROW] (-1: none), direction F[p, _W], distance F[p, _DE],
    barycentrics F[p, _G] and density F[p, _PN]."""
    row, w0, w1, w2, dist, g0, g1, g2, p_n = emitter_sample_kept(
        em, F[p, _X], F[p, _X + 1], F[p, _X + 2], F[p, _N], F[p, _N + 1], F[p, _N + 2], F[p, _U + 2], F[p, _U + 3],
        F[p, _U + 4], cache, I[p, _I] + 1, exact, EX, I[p, _SL])
    _keep_emitter_point(p, F, I, row, w0, w1, w2, dist, g0, g1, g2, p_n)


@njit(cache=True, inline="always")
def _keep_emitter_point(p, F, I, row, w0, w1, w2, dist, g0, g1, g2, p_n):
    I[p, _ROW] = row
    F[p, _W], F[p, _W + 1], F[p, _W + 2] = w0, w1, w2
    F[p, _DE] = dist
    F[p, _G], F[p, _G + 1], F[p, _G + 2] = g0, g1, g2
    F[p, _PN] = p_n


@njit(cache=True, inline="always")
def _emitter_rows(act, live, vertex, F, I, em, W, PX, WL):
    """The emitter rows of the paths act[:live] at a later vertex (emitter_rows, from each
    path's point: its position, normal and the vertex's second draw of its stream) into PX[8]
    (-1: none) and PX[7] (the row's probability), in the order of act; the point's two numbers
    (the second draw's other half and the third draw's first) in F[p, _Q]. A pass of its own,
    and _emitter_point another: each path's chain of square roots and divisions is shorter,
    and the processor overlaps more of the next path's with it."""
    for q in range(live):
        p = act[q]
        base = np.uint64(I[p, _ST])
        PX[6, q], F[p, _Q] = _halves(base, 3 * vertex + 1)
        F[p, _Q + 1] = _halves(base, 3 * vertex + 2)[0]
        for k in range(3):
            PX[k, q] = F[p, _X + k]
            PX[3 + k, q] = F[p, _N + k]
    emitter_rows(em, PX, WL, W, live)


@njit(cache=True, inline="always")
def _emitter_point(p, q, F, I, em, PX):
    """Path p's point on its emitter row (act[q] = p: _emitter_rows's row and probability) at a
    later vertex (emitter_point), kept as _first_emitter_point keeps its own."""
    row = int(PX[8, q])
    I[p, _ROW] = row
    if row < 0:
        return
    row, w0, w1, w2, dist, g0, g1, g2, p_n = emitter_point(em, row, PX[7, q], PX[0, q], PX[1, q], PX[2, q],
                                                           F[p, _Q], F[p, _Q + 1])
    _keep_emitter_point(p, F, I, row, w0, w1, w2, dist, g0, g1, g2, p_n)


@njit(cache=True, inline="always")
def _sample(p, q, F, I, geo, sh, em, BD):
    """Path p (act[q]) at this vertex: its ray origin, its emitter sample's light if nothing is
    in the way (_emitter_point's, multiple importance sampling's weight in it), its bounce's
    direction (_bounces's, BD[:, q])."""
    x0, x1, x2 = F[p, _X], F[p, _X + 1], F[p, _X + 2]
    n0, n1, n2 = F[p, _N], F[p, _N + 1], F[p, _N + 2]
    ng0, ng1, ng2 = F[p, _NG], F[p, _NG + 1], F[p, _NG + 2]
    F[p, _O], F[p, _O + 1], F[p, _O + 2] = _local(geo, x0, x1, x2, ng0, ng1, ng2)
    cand = 0
    if em.k > 0:
        row, p_n = I[p, _ROW], F[p, _PN]
        if row >= 0 and p_n > 0:
            w0, w1, w2, dist = F[p, _W], F[p, _W + 1], F[p, _W + 2], F[p, _DE]
            g0, g1, g2 = F[p, _G], F[p, _G + 1], F[p, _G + 2]
            cos_x = _dot(n0, n1, n2, w0, w1, w2)
            cos_y = -_dot(em.nrm[row, 0], em.nrm[row, 1], em.nrm[row, 2], w0, w1, w2)
            if cos_x > 0 and (cos_y > 0 or em.two[row]) and _dot(ng0, ng1, ng2, w0, w1, w2) > 0:
                if g0 < 0 and em.etex[row] >= 0:  # a solid-angle sample on a textured emitter
                    g0, g1, g2 = _barycentric(em.tri, row, x0 + dist * w0, x1 + dist * w1, x2 + dist * w2)
                l0, l1, l2 = emitted(em, geo, sh, row, g0, g1, g2)
                p_b = cos_x / math.pi
                wgt = cos_x * p_n / (p_n * p_n + p_b * p_b)  # cos / p_n x the power heuristic
                # the shadow ray leaves from the origin offset along ng: along w it meets the
                # emitter's plane sooner (or later) by the offset's height over that plane over
                # w's cosine there, which a ray grazing the emitter (x on a surface beside or
                # facing it) makes far more than the offset
                gn = _dot(ng0, ng1, ng2, em.nrm[row, 0], em.nrm[row, 1], em.nrm[row, 2])
                F[p, _DE] = dist + geo.offset / geo.inv_scale * gn / cos_y
                F[p, _C] = F[p, _B] * l0 * wgt
                F[p, _C + 1] = F[p, _B + 1] * l1 * wgt
                F[p, _C + 2] = F[p, _B + 2] * l2 * wgt
                cand = 1
    I[p, _CAND] = cand
    d0, d1, d2 = BD[0, q], BD[1, q], BD[2, q]
    F[p, _D], F[p, _D + 1], F[p, _D + 2] = d0, d1, d2
    F[p, _CP] = _dot(d0, d1, d2, n0, n1, n2)
    I[p, _HIT] = -2 if _dot(d0, d1, d2, ng0, ng1, ng2) <= 0 else -1  # into its own surface: not cast


@njit(cache=True, inline="always")
def _bounces(act, live, vertex, F, I, PX, BD):
    """The bounce directions of the paths act[:live] at this vertex (cosine-weighted about
    each path's shading normal, at the first vertex by its texel's low-discrepancy numbers,
    deeper by the vertex's first draw of its stream) into BD (3, live), in the order of act:
    the numbers and normals gathered into PX's rows 12-13 and 3-5, then every path's direction
    in one loop without branches, which the processor runs in SIMD lanes."""
    for q in range(live):
        p = act[q]
        if vertex == 0:
            PX[12, q], PX[13, q] = F[p, _U], F[p, _U + 1]
        else:
            PX[12, q], PX[13, q] = _halves(np.uint64(I[p, _ST]), 3 * vertex)
        PX[3, q], PX[4, q], PX[5, q] = F[p, _N], F[p, _N + 1], F[p, _N + 2]
    for q in range(live):
        BD[0, q], BD[1, q], BD[2, q] = _cosine(PX[3, q], PX[4, q], PX[5, q], PX[12, q], PX[13, q])


@njit(cache=True, inline="always")
def _punctual(p, F, geo, lights, scene, occluded1, b, bi, ptr):
    """Path p's shadow rays to every punctual light, their light added where it arrives.
    Returns the rays cast."""
    o0, o1, o2 = F[p, _O], F[p, _O + 1], F[p, _O + 2]
    x0, x1, x2 = F[p, _X], F[p, _X + 1], F[p, _X + 2]
    n0, n1, n2 = F[p, _N], F[p, _N + 1], F[p, _N + 2]
    ng0, ng1, ng2 = F[p, _NG], F[p, _NG + 1], F[p, _NG + 2]
    cast = 0
    for l in range(len(lights.kind)):
        kind = lights.kind[l]
        if kind == 2:  # directional
            t0, t1, t2 = -lights.dir[l, 0], -lights.dir[l, 1], -lights.dir[l, 2]
            dist = lights.far
            fall = 1.0
        else:
            v0, v1, v2 = lights.pos[l, 0] - x0, lights.pos[l, 1] - x1, lights.pos[l, 2] - x2
            s2 = max(v0 * v0 + v1 * v1 + v2 * v2, 1e-300)
            dist = math.sqrt(s2)
            t0, t1, t2 = v0 / dist, v1 / dist, v2 / dist
            fall = 1.0 / s2
            if kind == 1:  # spot: glTF's smooth falloff between the cone angles
                cd = -_dot(t0, t1, t2, lights.dir[l, 0], lights.dir[l, 1], lights.dir[l, 2])
                co, ci = lights.cos_out[l], lights.cos_in[l]
                k = min(max((cd - co) / max(ci - co, 1e-4), 0.0), 1.0)
                fall *= k * k
        cos = _dot(n0, n1, n2, t0, t1, t2)
        if cos <= 0 or fall <= 0 or _dot(ng0, ng1, ng2, t0, t1, t2) <= 0:
            continue
        tried, free = _shadow(b, bi, ptr, scene, occluded1, geo, o0, o1, o2, t0, t1, t2, dist)
        cast += tried
        if free:
            w = cos * fall
            for k in range(3):
                F[p, _E + k] += F[p, _B + k] * lights.col[l, k] * w
    return cast


@njit(cache=True, inline="always")
def _rays(p, F, I, geo, lights, scene, intersect1, occluded1, b, bi, ptr):
    """Path p's rays at this vertex: a shadow ray to every punctual light (their light added
    where it arrives), one to its emitter sample (the same), its bounce (the face it hits, -1
    for the sky, and where on it). Returns the shadow rays and the bounce rays cast."""
    o0, o1, o2 = F[p, _O], F[p, _O + 1], F[p, _O + 2]
    cast = _punctual(p, F, geo, lights, scene, occluded1, b, bi, ptr) if len(lights.kind) else 0
    bounce = 0
    if I[p, _CAND]:
        tried, free = _shadow(b, bi, ptr, scene, occluded1, geo, o0, o1, o2, F[p, _W], F[p, _W + 1], F[p, _W + 2],
                              F[p, _DE])
        cast += tried
        if free:
            for k in range(3):
                F[p, _E + k] += F[p, _C + k]
    if I[p, _HIT] == -1:
        f = _intersect(b, bi, ptr, scene, intersect1, o0, o1, o2, F[p, _D], F[p, _D + 1], F[p, _D + 2], 4.0)
        bounce = 1
        if f >= 0:
            I[p, _HIT] = f
            F[p, _HU], F[p, _HV] = float(b[15]), float(b[16])
    return cast, bounce


@njit(cache=True, inline="always")
def _cast_shadows(n, L, slots, F, scene, occludedk, pb, pptr, valid, vptr):
    """The first n lanes of the shadow packet (paths slots[:n]): their emitter samples' light
    added where nothing is in the way."""
    _cast_packet(n, L, scene, occludedk, pptr, valid, vptr)
    for k in range(n):
        if not _lane_blocked(pb, L, k):
            p = slots[k]
            for c in range(3):
                F[p, _E + c] += F[p, _C + c]


@njit(cache=True, inline="always")
def _cast_bounces(n, L, slots, F, I, scene, intersectk, pb, pbi, pptr, valid, vptr):
    """The first n lanes of the bounce packet (paths slots[:n]): the face each hits and where."""
    _cast_packet(n, L, scene, intersectk, pptr, valid, vptr)
    for k in range(n):
        f = _lane_hit(pb, pbi, L, k)
        if f >= 0:
            p = slots[k]
            I[p, _HIT] = f
            F[p, _HU], F[p, _HV] = float(pb[_F_U * L + k]), float(pb[_F_V * L + k])


@njit(cache=True, inline="always")
def _rays_packed(act, live, F, I, geo, lights, scene, occluded1, intersectk, occludedk, L, b, bi, ptr, sb, sptr,
                 bb, bbi, bptr, valid, vptr, slots):
    """_rays for the paths act[:live], their emitter samples' shadow rays and their bounces
    each gathered L at a time into a packet (full packets, the paths in order: at the first
    vertex a point's paths, which share its origin), the punctual lights' rays one at a time.
    sb, bb: the shadow and the bounce packets (bbi the same words as uint32, sptr, bptr
    their addresses); slots (2L,) the paths in their lanes. Returns the shadow and the bounce
    rays cast."""
    cast = 0
    bounce = 0
    ns = 0
    nb = 0
    for q in range(live):
        p = act[q]
        if len(lights.kind):
            cast += _punctual(p, F, geo, lights, scene, occluded1, b, bi, ptr)
        if I[p, _CAND]:
            reach = _reach(geo, F[p, _DE])
            if reach > 0:
                _set_lane(sb, L, ns, F[p, _O], F[p, _O + 1], F[p, _O + 2], F[p, _W], F[p, _W + 1], F[p, _W + 2],
                          reach)
                slots[ns] = p
                ns += 1
                if ns == L:
                    _cast_shadows(ns, L, slots, F, scene, occludedk, sb, sptr, valid, vptr)
                    cast += ns
                    ns = 0
        if I[p, _HIT] == -1:
            _set_lane(bb, L, nb, F[p, _O], F[p, _O + 1], F[p, _O + 2], F[p, _D], F[p, _D + 1], F[p, _D + 2], 4.0)
            _set_lane_hit(bbi, L, nb)
            slots[L + nb] = p
            nb += 1
            if nb == L:
                _cast_bounces(nb, L, slots[L:], F, I, scene, intersectk, bb, bbi, bptr, valid, vptr)
                bounce += nb
                nb = 0
    if ns:
        _cast_shadows(ns, L, slots, F, scene, occludedk, sb, sptr, valid, vptr)
        cast += ns
    if nb:
        _cast_bounces(nb, L, slots[L:], F, I, scene, intersectk, bb, bbi, bptr, valid, vptr)
        bounce += nb
    return cast, bounce


@njit(cache=True, inline="always")
def _hit(p, vertex, F, I, key, seed, bounces, roulette, geo, sh, em, sky, gather, GE, GOK, GUV, GNEAR, b, W, cache,
         exact, EX):
    """Path p's bounce at this vertex: the sky where it missed, the emission it found, the
    albedo, the final gather, Russian roulette, and its next vertex. Returns whether the path
    goes on."""
    f = I[p, _HIT]
    if f == -2:
        return False  # into its own surface
    b0, b1, b2 = F[p, _B], F[p, _B + 1], F[p, _B + 2]
    d0, d1, d2 = F[p, _D], F[p, _D + 1], F[p, _D + 2]
    if f == -1:  # the sky
        if sky.mode != 0:
            r, g, bl = sky_radiance(sky, d0, d1, d2)
            F[p, _E] += b0 * math.pi * r
            F[p, _E + 1] += b1 * math.pi * g
            F[p, _E + 2] += b2 * math.pi * bl
        return False
    first = vertex == 0
    cos_in = _dot(geo.FN[f, 0], geo.FN[f, 1], geo.FN[f, 2], d0, d1, d2)
    if cos_in > 0 and not geo.two_sided[f]:
        if first:
            I[p, _IN] = 1
        return False
    x0, x1, x2 = F[p, _X], F[p, _X + 1], F[p, _X + 2]
    g1, g2 = F[p, _HU], F[p, _HV]
    g0 = 1.0 - g1 - g2
    a, bb, c = geo.F[f, 0], geo.F[f, 1], geo.F[f, 2]
    y0 = g0 * geo.V[a, 0] + g1 * geo.V[bb, 0] + g2 * geo.V[c, 0]
    y1 = g0 * geo.V[a, 1] + g1 * geo.V[bb, 1] + g2 * geo.V[c, 1]
    y2 = g0 * geo.V[a, 2] + g1 * geo.V[bb, 2] + g2 * geo.V[c, 2]
    if geo.emits[f]:
        n0, n1, n2 = F[p, _N], F[p, _N + 1], F[p, _N + 2]
        dist = math.sqrt((y0 - x0) ** 2 + (y1 - x1) ** 2 + (y2 - x2) ** 2)
        l0, l1, l2 = emitted(em, geo, sh, geo.row[f], g0, g1, g2)
        if first and exact:
            p_n = exact_pdf(em, x0, x1, x2, n0, n1, n2, geo.row[f], d0, d1, d2, dist, EX, I[p, _SL], cache,
                            I[p, _I] + 1)
        else:
            p_n = emitter_pdf(em, W, 0, x0, x1, x2, n0, n1, n2, geo.row[f], d0, d1, d2, dist)
        p_b = F[p, _CP] / math.pi
        w = math.pi * p_b * p_b / (p_b * p_b + p_n * p_n) if p_b + p_n > 0 else math.pi
        F[p, _E] += b0 * l0 * w
        F[p, _E + 1] += b1 * l1 * w
        F[p, _E + 2] += b2 * l2 * w
    depth = vertex + 1  # reflections at the hit
    if depth > bounces and not roulette:
        return False
    r0, r1, r2 = albedo(geo, sh, f, g0, g1, g2)
    if gather and first and cos_in < 0:
        far = (y0 - x0) ** 2 + (y1 - x1) ** 2 + (y2 - x2) ** 2 > GNEAR[f] * GNEAR[f]
        if far:  # the light leaving the landing point, from the first pass's map
            gu = g0 * GUV[f, 0, 0] + g1 * GUV[f, 1, 0] + g2 * GUV[f, 2, 0]
            gv = g0 * GUV[f, 0, 1] + g1 * GUV[f, 1, 1] + g2 * GUV[f, 2, 1]
            readable, l0, l1, l2 = _map_bilinear(GE, GOK, gu, gv)
            if readable:
                F[p, _E] += b0 * r0 * l0
                F[p, _E + 1] += b1 * r1 * l1
                F[p, _E + 2] += b2 * r2 * l2
                return False
    b0, b1, b2 = b0 * r0, b1 * r1, b2 * r2
    if depth > bounces:  # Russian roulette: go on with the albedo's largest part
        q = min(max(max(r0, max(r1, r2)), 0.05), 0.95)
        if vertex > 0:  # the second half of the vertex's third draw
            rr = _halves(np.uint64(I[p, _ST]), 3 * vertex + 2)[1]
        else:
            rr = hash3(key[I[p, _I]], I[p, _J], seed * 64 * 8 + 5)
        if rr >= q:
            return False
        b0, b1, b2 = b0 / q, b1 / q, b2 / q
    if b0 <= 0 and b1 <= 0 and b2 <= 0:
        return False
    sgn = -1.0 if cos_in > 0 else 1.0
    gy0, gy1, gy2 = sgn * geo.FN[f, 0], sgn * geo.FN[f, 1], sgn * geo.FN[f, 2]
    if geo.flat[f]:  # its corners' normals are its own
        s0, s1, s2 = gy0, gy1, gy2
    else:
        s0 = g0 * geo.VN[a, 0] + g1 * geo.VN[bb, 0] + g2 * geo.VN[c, 0]
        s1 = g0 * geo.VN[a, 1] + g1 * geo.VN[bb, 1] + g2 * geo.VN[c, 1]
        s2 = g0 * geo.VN[a, 2] + g1 * geo.VN[bb, 2] + g2 * geo.VN[c, 2]
        s0, s1, s2 = _unit3(s0, s1, s2)
        if _dot(s0, s1, s2, gy0, gy1, gy2) < 0:
            s0, s1, s2 = -s0, -s1, -s2
        if s0 == 0 and s1 == 0 and s2 == 0:
            s0, s1, s2 = gy0, gy1, gy2
    F[p, _X], F[p, _X + 1], F[p, _X + 2] = y0, y1, y2
    F[p, _N], F[p, _N + 1], F[p, _N + 2] = s0, s1, s2
    F[p, _NG], F[p, _NG + 1], F[p, _NG + 2] = gy0, gy1, gy2
    F[p, _B], F[p, _B + 1], F[p, _B + 2] = b0, b1, b2
    return True


def ld_table(n: int) -> np.ndarray:
    """(n, 5) the first-vertex numbers of a texel's paths 0..n-1: the Sobol' (0, 2)-sequence
    (the bounce), Halton's radical inverses in bases 3, 5 and 7 (the emitter sample)."""
    out = np.empty((n, 5))
    for j in range(n):
        out[j, 0], out[j, 1] = sobol2(j)
        out[j, 2] = radical_inverse(j, 3)
        out[j, 3] = radical_inverse(j, 5)
        out[j, 4] = radical_inverse(j, 7)
    return out
