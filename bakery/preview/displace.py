"""Displacement mapping for the preview: the low tessellated and moved by its baked height map,
so that its silhouette is the high's (a bump or normal map only changes the shading).

Each triangle is split into n^2 (n segments per edge, the same n everywhere so that neighbours
share their edge points and no crack opens). Every new vertex interpolates the low's position,
normal, UV and MikkTSpace frame (so the normal map decodes exactly as on the low), and moves
along the interpolated *ray* normal (the smooth normal of `--ray-normals smooth`, along which the
bake measured the height) by scale * height(uv), the height sampled bilinearly.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bakery.mesh import Mesh, with_normals

MAX_TRIANGLES = 4_000_000  # `auto` stops splitting here (the rasterizer's memory)


def auto_segments(low: Mesh, height_shape: tuple[int, int], *, max_triangles: int = MAX_TRIANGLES) -> int:
    """Segments per edge so that the edges span about a texel of the height map: the 90th
    percentile of the triangles' longest UV edge, in texels (at most max_triangles in all)."""
    H, W = height_shape
    uv = low.uv[low.faces] * np.array([W, H])
    edges = np.linalg.norm(uv - np.roll(uv, 1, axis=1), axis=2).max(axis=1)
    n = int(np.ceil(np.percentile(edges, 90))) if len(edges) else 1
    cap = int(np.floor(np.sqrt(max_triangles / max(1, low.n_faces))))
    return int(np.clip(n, 1, max(1, cap)))


def _pattern(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Barycentrics (P, 3) of the points (i, j), i + j <= n, and the n^2 sub-triangles (T, 3)
    over them, wound as the triangle is."""
    idx = {}
    pts = []
    for j in range(n + 1):
        for i in range(n + 1 - j):
            idx[i, j] = len(pts)
            pts.append((1.0 - (i + j) / n, i / n, j / n))
    tris = []
    for j in range(n):
        for i in range(n - j):
            tris.append((idx[i, j], idx[i + 1, j], idx[i, j + 1]))
            if i + j <= n - 2:
                tris.append((idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]))
    return np.array(pts), np.array(tris, dtype=np.int64)


def displace(low: Mesh, height: np.ndarray, *, segments: int, scale: float = 1.0) -> tuple[Mesh, dict]:
    """The low tessellated (`segments` per edge) and displaced by height (H, W) mesh units along
    its smooth ray normals. Returns the mesh (with per-vertex TANGENT from the low's frames) and
    counts for the summary."""
    from bakery.bake.raysource import smooth_corner_normals
    from bakery.bake.sampling import sample_bilinear
    from bakery.bake.tangents import mesh_tangents

    if low.uv is None:
        raise ValueError("displacement needs UVs")
    low, _ = with_normals(low)
    frames = mesh_tangents(low)
    bary, sub = _pattern(max(1, int(segments)))
    ray = smooth_corner_normals(low, low.part)  # (F, 3, 3)
    corner = np.concatenate([low.vertices[low.faces], low.normals[low.faces], low.uv[low.faces],
                             frames.tangent, frames.sign[:, :, None], ray], axis=2)  # (F, 3, 15)
    F, P = low.n_faces, len(bary)
    # every triangle's points: (F, P, 15), one einsum
    vals = np.einsum("pk,fkc->fpc", bary, corner).reshape(F * P, -1)
    pos, nrm, uv, tan, sgn, rn = (vals[:, 0:3], vals[:, 3:6], vals[:, 6:8], vals[:, 8:11], vals[:, 11],
                                  vals[:, 12:15])
    rn = rn / np.maximum(np.linalg.norm(rn, axis=1, keepdims=True), 1e-300)
    h = sample_bilinear(np.asarray(height, np.float32)[:, :, None], uv)[:, 0].astype(np.float64)
    h = np.where(np.isfinite(h), h, 0.0)
    pos = pos + (scale * h)[:, None] * rn
    nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    tangents = np.concatenate([tan, np.where(sgn >= 0, 1.0, -1.0)[:, None]], axis=1)
    faces = (np.arange(F)[:, None, None] * P + sub[None]).reshape(-1, 3)
    mesh = dataclasses.replace(low, vertices=pos, faces=faces, normals=nrm, uv=uv, tangents=tangents, colors=None,
                               uv1=None, material=None, part=None, part_names=(), name=f"{low.name} (displaced)")
    return mesh, {"segments": int(segments), "triangles": int(len(faces)), "height_range": [float(h.min()),
                                                                                             float(h.max())]}
