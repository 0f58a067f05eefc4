"""Mean curvature of the high, per triangle, from the change of its shading normals across it: a
shape operator fitted to the normal differences along its three edges (as Rusinkiewicz 2004
estimates it), the hit taking its triangle's.

H = (k1 + k2) / 2 in 1 / mesh units, positive where the surface bulges outward (a sphere of
radius r with outward normals: 1 / r). Because the estimate follows the normals the map is baked
from, a face with flat shading (equal normals at its corners: the flat faces of a hard-surface
model, either side of a split crease) reads exactly 0, and a bevel reads as a ridge of its own
width, to the triangle: averaging per vertex would spread a bevel's curvature into the flat
triangles beside it. Measured against closed forms and pymeshlab's estimators by
samples/bench_curvature.py.
"""

from __future__ import annotations

import numpy as np


def mean_curvature(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, *, piece: int = 1 << 16) -> np.ndarray:
    """(F,) float64 face_mean_curvature of every triangle, `piece` triangles at a time."""
    out = np.empty(len(faces))
    for a in range(0, len(faces), piece):
        out[a:a + piece] = face_mean_curvature(vertices, faces[a:a + piece], normals)
    return out


def face_mean_curvature(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(F,) float64 mean curvature of each triangle: half the trace of the 2x2 symmetric shape
    operator S that best maps its edges to the differences of its corners' unit normals
    (dn = S de, least squares over the three edges), in the triangle's own tangent frame.

    vertices (V, 3), faces (F, 3), normals (V, 3) unit vertex normals. Degenerate triangles get 0.
    """
    P = vertices[faces]  # (F, 3, 3)
    N = normals[faces]
    e = np.roll(P, -1, axis=1) - P  # edge k: corner k -> k+1
    dn = np.roll(N, -1, axis=1) - N
    fn = np.cross(e[:, 0], -e[:, 2])
    area2 = np.linalg.norm(fn, axis=1)
    ok = area2 > 0
    fn = fn / np.where(ok, area2, 1.0)[:, None]
    l0 = np.linalg.norm(e[:, 0], axis=1)
    u = e[:, 0] / np.where(l0 > 0, l0, 1.0)[:, None]
    v = np.cross(fn, u)
    eu, ev = np.einsum("fkj,fj->fk", e, u), np.einsum("fkj,fj->fk", e, v)
    nu, nv = np.einsum("fkj,fj->fk", dn, u), np.einsum("fkj,fj->fk", dn, v)
    # unknowns (a, b, c) of S = [[a, b], [b, c]]: a eu + b ev = nu, b eu + c ev = nv per edge; the
    # normal equations' matrix is [[p, q, 0], [q, p + s, q], [0, q, s]] (p = sum eu^2,
    # q = sum eu ev, s = sum ev^2) with right side (r0, r1, r2), and by Cramer's rule the trace
    # a + c = (s r0 + p r2 - q r1) / (p s - q^2)
    p_, q_, s_ = (eu * eu).sum(1), (eu * ev).sum(1), (ev * ev).sum(1)
    r0, r1, r2 = (nu * eu).sum(1), (nu * ev + nv * eu).sum(1), (nv * ev).sum(1)
    det = p_ * s_ - q_ * q_
    good = ok & (det > 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = 0.5 * (s_ * r0 + p_ * r2 - q_ * r1) / np.where(good, det, 1.0)
    return np.where(good, h, 0.0)


def vertex_mean_curvature(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray,
                          *, piece: int = 1 << 16) -> np.ndarray:
    """(V,) float64 mean curvature at each vertex: its triangles' (face_mean_curvature),
    area-weighted (the per-vertex estimate, for comparisons with other per-vertex estimators).
    Vertices split where the normals are (a crease) average their own side's triangles only."""
    acc = np.zeros(len(vertices))
    wsum = np.zeros(len(vertices))
    for a in range(0, len(faces), piece):
        f = faces[a:a + piece]
        h = face_mean_curvature(vertices, f, normals)
        area = 0.5 * np.linalg.norm(np.cross(vertices[f[:, 1]] - vertices[f[:, 0]],
                                             vertices[f[:, 2]] - vertices[f[:, 0]]), axis=1)
        for k in range(3):
            acc += np.bincount(f[:, k], weights=area * h, minlength=len(vertices))
            wsum += np.bincount(f[:, k], weights=area, minlength=len(vertices))
    return np.where(wsum > 0, acc / np.where(wsum > 0, wsum, 1.0), 0.0)


def painter_scale(values: np.ndarray) -> float:
    """The |H| that a painter's curvature map shows as white (convex) or black (concave): the
    99th percentile of |H| over the texels (1 % saturate; a constant curvature, all of it),
    1 when the surface is flat."""
    a = np.abs(np.asarray(values, np.float64))
    a = a[np.isfinite(a)]
    if a.size == 0:
        return 1.0
    s = float(np.percentile(a, 99.0))
    return s if s > 0 else (float(a.max()) if a.max() > 0 else 1.0)


def painter_values(h: np.ndarray, scale: float) -> np.ndarray:
    """0.5 + 0.5 H / scale, clipped to 0..1: grey flat, white convex, black concave."""
    return np.clip(0.5 + 0.5 * np.asarray(h, np.float64) / scale, 0.0, 1.0).astype(np.float32)
