"""Sampling the emissive triangles from a point: which one, and where on it.

A texel of a light map lit by a big emitter (a ceiling panel, a window, every wall of a furnace)
is only as good as its next-event estimate; sampling the emitters by area alone leaves a
percent of noise per texel even at hundreds of samples. So, from a shading point x with normal n:

- the triangles are grouped into clusters (at most 64: the same material and facing, then
  Morton order), each with a bounding sphere, a cone of normals and its power. A cluster is
  chosen with probability proportional to its power times bounds of the cosines at both ends
  over its squared distance (Conty Estevez and Kulla 2018, one level); a cluster wholly below
  x's horizon or facing away from x is never chosen, and contributes nothing;
- within a cluster of at most 16 triangles, a triangle is chosen in proportion to its emitted
  luminance times the solid angle it covers (taken as area x cosine / distance^2 at its
  centroid: a few operations, where the exact one takes an arc tangent) times how far its
  corners rise above x's horizon (0 when none does); in bigger clusters (over 1024 emissive
  triangles) by power;
- on a triangle near x (its longest edge longer than x's distance to its plane, Cycles' rule):
  a direction uniform over its solid angle, computed exactly (Van Oosterom and Strackee; Arvo
  1995), so that a uniform emitter fully in view leaves only the cosine at x to vary (below
  1e-3 sr by area: Arvo's formulas lose their precision there); on a farther one a point
  uniform over its area, where the two samplings differ little and area sampling costs a few
  operations instead of a few dozen.

kernels.emitter_pdf gives the density, per solid angle, of the same choice for a direction that
found an emitter by itself (the bounce), for multiple importance sampling. Here: the clusters.

At a texel's own points, whose many paths share the point, the choice is better made exactly
where the emitters are few enough (kernels.exact_weights: every triangle by its radiance x the
integral of the cosine over its solid angle above the horizon, Lambert's formula; on it a
direction over its solid angle down to 1e-4 sr, warped towards the cosine; kernels.exact_pdf
its density; from the point itself a row it cannot see gets no share, from a texel's mean
every row keeps 1/64 between them): the clusters and estimates above serve the deeper
vertices, each one sample.
"""

from __future__ import annotations

import numpy as np

FINE = 16  # triangles per cluster chosen by their solid angle
MAX_CLUSTERS = 64


def _morton(p: np.ndarray) -> np.ndarray:
    lo, hi = p.min(axis=0), p.max(axis=0)
    q = ((p - lo) / np.maximum(hi - lo, 1e-300) * 1023).astype(np.uint64)
    code = np.zeros(len(p), np.uint64)
    for bit in range(10):
        for k in range(3):
            code |= ((q[:, k] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(3 * bit + k)
    return code


class EmitterSet:
    """The emissive triangles in clusters (module docstring). Rows are in cluster order:
    faces (k,) the mesh's face of each; tri (k, 3, 3); normal (k, 3); area, radiance,
    power (k,); two_sided (k,); start (C + 1,) each cluster's first row; row (F,) each mesh
    face's row, -1 for faces that do not emit."""

    def __init__(self, vertices, faces, fn, area, emit_faces, luminance, two_sided):
        k = len(emit_faces)
        keep = (luminance > 0) & (area[emit_faces] > 0)
        emit_faces, luminance = emit_faces[keep], luminance[keep]
        k = len(emit_faces)
        self.k = k
        tri = vertices[faces[emit_faces]]
        centroid = tri.mean(axis=1)
        nrm = fn[emit_faces]
        # group: same facing (the normal's dominant axis and sign), then Morton order
        axis = np.argmax(np.abs(nrm), axis=1)
        sign = np.take_along_axis(nrm, axis[:, None], 1)[:, 0] < 0
        group = axis * 2 + sign
        order = np.lexsort((_morton(centroid) if k else np.zeros(0, np.uint64), group))
        emit_faces, luminance, group = emit_faces[order], luminance[order], group[order]
        self.size = max(FINE, -(-k // MAX_CLUSTERS))
        self.coarse = self.size > FINE  # triangles chosen by power, not by solid angle
        starts = []
        g_start = np.flatnonzero(np.r_[True, group[1:] != group[:-1]]) if k else np.zeros(0, np.int64)
        bounds = np.r_[g_start, k]
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            starts.extend(range(int(lo), int(hi), self.size))
        # too many clusters from many facings: merge consecutive ones in Morton order
        if len(starts) > MAX_CLUSTERS:
            step = -(-k // MAX_CLUSTERS)
            starts = list(range(0, k, step))
            self.coarse = step > FINE
        self.start = np.array(starts + [k], np.int64)
        self.size = int(np.diff(self.start).max()) if k else 1
        self.faces = emit_faces
        self.tri = vertices[faces[emit_faces]]
        self.normal = fn[emit_faces]
        self.area = area[emit_faces]
        self.radiance = luminance
        self.power = self.area * luminance
        self.two_sided = two_sided[emit_faces]
        self.row = np.full(len(faces), -1, np.int64)
        self.row[emit_faces] = np.arange(k)
        self.cluster = np.repeat(np.arange(len(starts)), np.diff(self.start))
        edges = self.tri[:, [1, 2, 0]] - self.tri
        self.edge2 = np.einsum("ijk,ijk->ij", edges, edges).max(axis=1, initial=0.0)  # the longest edge squared
        self.centroid = self.tri.mean(axis=1)
        self._clusters()

    @property
    def n_clusters(self) -> int:
        return len(self.start) - 1

    def _clusters(self) -> None:
        C = self.n_clusters
        c = self.cluster
        pts = self.tri.reshape(-1, 3)
        owner = np.repeat(c, 3)
        cnt = np.bincount(owner, minlength=C)
        centre = np.stack([np.bincount(owner, weights=pts[:, j], minlength=C) for j in range(3)], 1) / cnt[:, None]
        r = np.sqrt(np.einsum("ij,ij->i", pts - centre[owner], pts - centre[owner]))
        self.centre = centre
        self.radius = np.maximum(np.maximum.reduceat(r, self.start[:-1] * 3), 0.0) * (1 + 1e-9)
        w = self.area[:, None] * self.normal
        axis = np.stack([np.bincount(c, weights=w[:, j], minlength=C) for j in range(3)], 1)
        length = np.linalg.norm(axis, axis=1)
        self.axis = axis / np.maximum(length, 1e-300)[:, None]
        cosang = np.einsum("ij,ij->i", self.normal, self.axis[c])
        cos_beta = np.minimum.reduceat(cosang, self.start[:-1])
        cos_beta = np.where(length > 0, cos_beta, -1.0)
        self.cos_beta = np.clip(cos_beta, -1.0, 1.0)
        self.sin_beta = np.sqrt(1.0 - self.cos_beta ** 2)
        self.c_power = np.bincount(c, weights=self.power, minlength=C)
        self.c_two_sided = np.bincount(c, weights=self.two_sided.astype(float), minlength=C) > 0

    def kernel_tuple(self, factor=None, texture=None):
        """The arrays as kernels.Emitters; factor (k, 3) and texture (k,) each row's emitted
        radiance factor and emissive texture (an index into the tracer's texture table, -1 for
        none): by default the row's luminance, untextured."""
        from bakery.lightmap.kernels import Emitters

        c = np.ascontiguousarray
        if factor is None:
            factor = np.repeat(self.radiance[:, None], 3, axis=1)
        if texture is None:
            texture = np.full(self.k, -1, np.int64)
        return Emitters(self.k, c(self.faces), c(self.tri), c(self.normal), c(self.area), c(self.radiance),
                        c(self.two_sided), c(self.power), c(self.start), c(self.centre), c(self.radius),
                        c(self.axis), c(self.cos_beta), c(self.sin_beta), c(self.c_power), c(self.c_two_sided),
                        c(self.cluster), bool(self.coarse), int(self.size),
                        np.r_[0.0, np.cumsum(self.power)], c(self.edge2), c(self.centroid),
                        c(factor, np.float64), c(texture, np.int64))
