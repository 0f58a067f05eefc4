"""Texel sampling: rasterize the low mesh in UV space.

Every texel is split into K x K sub-samples on a regular grid; the sample grid is just the
image at K times the resolution, so sample (I, J) sits at pixel (x, y) = ((J + 0.5) / K,
(I + 0.5) / K) and belongs to texel (I // K, J // K). A sample is covered by a triangle when
its barycentric coordinates are all >= 0 (a tiny tolerance closes cracks between
neighbouring triangles); when several triangles cover a sample (shared edges, overlapping
charts) the lowest triangle index wins, so the result is deterministic.

Work is done in bands of sample rows (tiles), so memory stays bounded at any resolution.
"""

from __future__ import annotations

import dataclasses
from typing import Iterator

import numpy as np

from .conventions import uv_to_pixel

# barycentric tolerance (relative): closes floating-point cracks along shared edges
_EDGE_EPS = 1e-9


@dataclasses.dataclass(frozen=True)
class SampleTile:
    """Samples of one band of texel rows.

    row0, row1 : texel rows [row0, row1) of the image this tile covers
    texel : (n,) int64 flat texel index in the whole image (row * W + col), in no particular order
    face : (n,) int64 low-mesh triangle of each sample
    bary : (n, 3) float64 barycentric coordinates of each sample in its triangle
    overlaps : samples that more than one triangle's interior covered
    overlap_faces : (k,) int64 the triangles involved in those overlaps (unique)
    """

    row0: int
    row1: int
    texel: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    overlaps: int
    overlap_faces: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))


def interpolate(corner: np.ndarray, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """Barycentric interpolation of per-corner attributes (F, 3, k) at samples (face (n,),
    bary (n, 3)) -> (n, k) float64."""
    F, _, k = corner.shape
    rows = np.take(corner.reshape(F, 3 * k), face, axis=0).reshape(-1, 3, k)
    return np.einsum("nc,nck->nk", bary, rows)


def triangle_pixel_coords(uv_tri: np.ndarray, height: int, width: int, k: int) -> np.ndarray:
    """(F, 3, 2) float64 pixel coordinates (x right, y down) in the K-times sample grid."""
    return uv_to_pixel(uv_tri, height * k, width * k)


class TriangleScanner:
    """2D triangles in pixel coordinates, prepared for scanline rasterization in row bands.

    pix : (F, 3, 2) float64 (x right, y down), pixel centres at integer + 0.5, on a grid of
    `height` rows and `width` columns. usable : (F,) bool, triangles that may be drawn.
    """

    def __init__(self, pix: np.ndarray, height: int, width: int, usable: np.ndarray | None = None):
        self.pix = pix = np.asarray(pix, dtype=np.float64)
        self.H, self.W = H, W = int(height), int(width)
        F = pix.shape[0]
        ok = np.ones(F, dtype=bool) if usable is None else np.asarray(usable, dtype=bool).copy()
        x, y = pix[..., 0], pix[..., 1]
        with np.errstate(invalid="ignore"):
            # sample centres J + 0.5 inside [min, max]: J from ceil(min - 0.5) to floor(max - 0.5)
            self.jmin = np.clip(np.nan_to_num(np.ceil(x.min(axis=1) - 0.5), nan=W), 0, W).astype(np.int64)
            self.jmax = np.clip(np.nan_to_num(np.floor(x.max(axis=1) - 0.5), nan=-1), -1, W - 1).astype(np.int64)
            self.imin = np.clip(np.nan_to_num(np.ceil(y.min(axis=1) - 0.5), nan=H), 0, H).astype(np.int64)
            self.imax = np.clip(np.nan_to_num(np.floor(y.max(axis=1) - 0.5), nan=-1), -1, H - 1).astype(np.int64)
        ok &= (self.jmax >= self.jmin) & (self.imax >= self.imin)
        # signed doubled area in pixel space; mirrored charts are negative
        self.area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
        ok &= np.abs(self.area) > 0
        tris = np.flatnonzero(ok)
        self.tris = tris[np.argsort(self.imin[tris], kind="stable")]
        self._t_imin, self._t_imax = self.imin[self.tris], self.imax[self.tris]

    def scan(self, s0: int, s1: int, budget: int = 1 << 20) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every (pixel, triangle) pair of rows [s0, s1) whose pixel centre is inside the triangle.

        Returns flat pixel index (row * W + col) (n,), triangle (n,), barycentrics (n, 3);
        a pixel covered by several triangles appears once per triangle.
        """
        hi = np.searchsorted(self._t_imin, s1, side="left")
        cand = self.tris[:hi][self._t_imax[:hi] >= s0]
        return _scan_band(self.pix, self.area, cand, self.jmin, self.jmax, self.imin, self.imax, s0, s1, self.W, budget)


class UVRaster:
    """The low mesh's triangles prepared for rasterization in bands of texel rows.

    Parameters
    ----------
    uv_tri : (F, 3, 2) float
        UVs of each triangle's corners.
    height, width : int
        Image size in texels.
    supersample : int
        K, samples per texel along each axis (K * K per texel).
    max_samples : int
        Upper bound on the samples of one band (sets the band height) and on the candidate
        samples tested at once.
    usable : (F,) bool, optional
        Triangles that may be rasterized (others are skipped).
    """

    def __init__(self, uv_tri, height, width, *, supersample=1, max_samples=1 << 20, usable=None):
        k = self.k = int(supersample)
        H, W = self.H, self.W = int(height), int(width)
        self.budget = int(max_samples)
        self.scanner = TriangleScanner(triangle_pixel_coords(np.asarray(uv_tri, dtype=np.float64), H, W, k),
                                       H * k, W * k, usable)
        # texel rows per band so that one band's samples fit the budget
        rows = max(1, self.budget // max(1, W * k * k))
        self.bands = [(r, min(H, r + rows)) for r in range(0, H, rows)]

    def rasterize(self, row0: int, row1: int) -> SampleTile:
        """The covered samples of texel rows [row0, row1), one triangle per sample."""
        k = self.k
        s0, s1 = row0 * k, row1 * k  # sample rows of this band
        sample, face, bary = self.scanner.scan(s0, s1, self.budget)
        return _dedup_band(sample, face, bary, s0, s1, self.W, k, row0, row1)


def iter_tiles(uv_tri, height, width, *, supersample=1, max_samples=1 << 20, usable=None) -> Iterator[SampleTile]:
    """Yield the covered samples band by band (see :class:`UVRaster` for the parameters)."""
    r = UVRaster(uv_tri, height, width, supersample=supersample, max_samples=max_samples, usable=usable)
    for row0, row1 in r.bands:
        yield r.rasterize(row0, row1)


def _scan_band(pix, area, cand, jmin, jmax, imin, imax, s0, s1, row_len, budget):
    """Scanline rasterization of the candidate triangles over sample rows [s0, s1): all pairs."""
    samples, faces, barys = [], [], []
    if cand.size:
        # one span per (triangle, sample row): where the row's centre line is inside
        r_lo = np.maximum(imin[cand], s0)
        r_hi = np.minimum(imax[cand], s1 - 1)
        ny = r_hi - r_lo + 1
        tri = np.repeat(cand, ny)
        first = np.repeat(np.cumsum(ny) - ny, ny)
        I = np.repeat(r_lo, ny) + (np.arange(len(tri)) - first)
        j0, j1, base, slope = _spans(pix, area, tri, I + 0.5, jmin, jmax)
        count = np.maximum(j1 - j0 + 1, 0)
        keep = count > 0
        tri, I, j0, count, base, slope = tri[keep], I[keep], j0[keep], count[keep], base[keep], slope[keep]
        # expand spans into samples, in chunks of at most `budget` samples
        csum = np.cumsum(count)
        start = 0
        while start < len(tri):
            done = csum[start - 1] if start else 0
            stop = max(int(np.searchsorted(csum, done + budget, side="right")), start + 1)
            sl = slice(start, stop)
            c = count[sl]
            n = int(c.sum())
            offset = np.arange(n) - np.repeat(np.cumsum(c) - c, c)
            J = np.repeat(j0[sl], c) + offset
            # barycentrics are affine along the row: w = base + slope * (x - x0)
            dx = (J + 0.5) - np.repeat(pix[tri[sl], 0, 0], c)
            w = np.repeat(base[sl], c, axis=0)
            w += np.repeat(slope[sl], c, axis=0) * dx[:, None]
            np.clip(w, 0.0, 1.0, out=w)
            w /= w.sum(axis=1, keepdims=True)
            samples.append(np.repeat(I[sl] * row_len, c) + J)
            faces.append(np.repeat(tri[sl], c))
            barys.append(w)
            start = stop
    if samples:
        return np.concatenate(samples), np.concatenate(faces), np.concatenate(barys)
    return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3))


def _dedup_band(sample, face, bary, s0, s1, W, k, row0, row1):
    """One triangle per sample, the lowest index (no sort: a scatter-min over the band)."""
    row_len = W * k
    band = (s1 - s0) * row_len
    local = sample - s0 * row_len
    hits = np.bincount(local, minlength=band)
    overlaps = 0
    overlap_faces = np.zeros(0, np.int64)
    if len(local) and hits.max() > 1:
        dup = hits[local] > 1
        winner = np.full(band, np.iinfo(np.int64).max, dtype=np.int64)
        np.minimum.at(winner, local[dup], face[dup])
        keep = ~dup | (winner[local] == face)
        # overlaps: samples strictly inside more than one triangle (not just on a shared edge)
        inner = dup & (bary > 1e-7).all(axis=1)
        n_inner = np.bincount(local[inner], minlength=band)
        overlaps = int((n_inner > 1).sum())
        if overlaps:
            overlap_faces = np.unique(face[inner & (n_inner[local] > 1)])
        local, face, bary = local[keep], face[keep], bary[keep]
    # sample (I, J) of the band's K-grid -> texel index in the whole image
    I = local // row_len + s0
    J = local % row_len
    texel = (I // k) * W + (J // k)
    return SampleTile(row0, row1, texel, face, bary, overlaps, overlap_faces)


def _spans(pix, area, tri, y, jmin, jmax):
    """Covered sample columns [j0, j1] of each triangle `tri` on the line y, and the
    barycentrics there as base + slope * (x - x0).

    In coordinates relative to corner 0, (dx, dy) = w1 e1 + w2 e2 with e1 = p1 - p0,
    e2 = p2 - p0, so w1 = (dx e2y - dy e2x) / A, w2 = (dy e1x - dx e1y) / A, w0 = 1 - w1 - w2.
    Each w_k >= -eps bounds dx from one side (or not at all when its slope is 0).
    """
    p = pix[tri]
    e1 = p[:, 1] - p[:, 0]
    e2 = p[:, 2] - p[:, 0]
    A = area[tri]
    dy = y - p[:, 0, 1]
    s1, s2 = e2[:, 1] / A, -e1[:, 1] / A
    slope = np.stack([-(s1 + s2), s1, s2], axis=1)
    b1, b2 = -dy * e2[:, 0] / A, dy * e1[:, 0] / A
    base = np.stack([1.0 - b1 - b2, b1, b2], axis=1)
    lo = np.full(len(tri), -np.inf)
    hi = np.full(len(tri), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = (-_EDGE_EPS - base) / slope  # where w_k crosses -eps
    for c in range(3):
        a = slope[:, c]
        lo = np.where(a > 0, np.maximum(lo, bound[:, c]), lo)
        hi = np.where(a < 0, np.minimum(hi, bound[:, c]), hi)
        hi = np.where((a == 0) & (base[:, c] < -_EDGE_EPS), -np.inf, hi)
    x0 = p[:, 0, 0]
    # sample centres J + 0.5 in [x0 + lo, x0 + hi], within the triangle's box
    with np.errstate(invalid="ignore"):
        j0 = np.ceil(np.maximum(x0 + lo - 0.5, jmin[tri] - 1.0))
        j1 = np.floor(np.minimum(x0 + hi - 0.5, jmax[tri] + 1.0))
    j0 = np.maximum(np.nan_to_num(j0, nan=1.0, posinf=1.0, neginf=0.0), jmin[tri]).astype(np.int64)
    j1 = np.minimum(np.nan_to_num(j1, nan=0.0, posinf=0.0, neginf=-1.0), jmax[tri]).astype(np.int64)
    return j0, j1, base, slope
