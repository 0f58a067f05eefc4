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
    """

    row0: int
    row1: int
    texel: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    overlaps: int


def triangle_pixel_coords(uv_tri: np.ndarray, height: int, width: int, k: int) -> np.ndarray:
    """(F, 3, 2) float64 pixel coordinates (x right, y down) in the K-times sample grid."""
    return uv_to_pixel(uv_tri, height * k, width * k)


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
        pix = self.pix = triangle_pixel_coords(np.asarray(uv_tri, dtype=np.float64), H, W, k)
        F = pix.shape[0]
        ok = np.ones(F, dtype=bool) if usable is None else np.asarray(usable, dtype=bool).copy()
        x, y = pix[..., 0], pix[..., 1]
        # sample centres J + 0.5 inside [min, max]: J from ceil(min - 0.5) to floor(max - 0.5)
        self.jmin = np.clip(np.ceil(x.min(axis=1) - 0.5), 0, W * k).astype(np.int64)
        self.jmax = np.clip(np.floor(x.max(axis=1) - 0.5), -1, W * k - 1).astype(np.int64)
        self.imin = np.clip(np.ceil(y.min(axis=1) - 0.5), 0, H * k).astype(np.int64)
        self.imax = np.clip(np.floor(y.max(axis=1) - 0.5), -1, H * k - 1).astype(np.int64)
        ok &= (self.jmax >= self.jmin) & (self.imax >= self.imin)
        # signed doubled area in pixel space; mirrored charts are negative
        self.area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
        ok &= np.abs(self.area) > 0
        tris = np.flatnonzero(ok)
        self.tris = tris[np.argsort(self.imin[tris], kind="stable")]
        self._t_imin, self._t_imax = self.imin[self.tris], self.imax[self.tris]
        # texel rows per band so that one band's samples fit the budget
        rows = max(1, self.budget // max(1, W * k * k))
        self.bands = [(r, min(H, r + rows)) for r in range(0, H, rows)]

    def rasterize(self, row0: int, row1: int) -> SampleTile:
        """The covered samples of texel rows [row0, row1)."""
        k = self.k
        s0, s1 = row0 * k, row1 * k  # sample rows of this band
        # triangles whose row span meets the band
        hi = np.searchsorted(self._t_imin, s1, side="left")
        cand = self.tris[:hi][self._t_imax[:hi] >= s0]
        return _rasterize_band(self.pix, self.area, cand, self.jmin, self.jmax, self.imin, self.imax,
                               s0, s1, self.W, k, row0, row1, self.budget)


def iter_tiles(uv_tri, height, width, *, supersample=1, max_samples=1 << 20, usable=None) -> Iterator[SampleTile]:
    """Yield the covered samples band by band (see :class:`UVRaster` for the parameters)."""
    r = UVRaster(uv_tri, height, width, supersample=supersample, max_samples=max_samples, usable=usable)
    for row0, row1 in r.bands:
        yield r.rasterize(row0, row1)


def _rasterize_band(pix, area, cand, jmin, jmax, imin, imax, s0, s1, W, k, row0, row1, budget):
    texels, faces, barys = [], [], []
    if cand.size:
        r_lo = np.maximum(imin[cand], s0)
        r_hi = np.minimum(imax[cand], s1 - 1)
        nx = jmax[cand] - jmin[cand] + 1
        ny = r_hi - r_lo + 1
        counts = nx * ny
        # split the candidate triangles into chunks of bounded candidate-sample count
        csum = np.cumsum(counts)
        start = 0
        while start < len(cand):
            base = csum[start - 1] if start else 0
            stop = int(np.searchsorted(csum, base + budget, side="right"))
            stop = max(stop, start + 1)
            sl = slice(start, stop)
            t, b, fidx = _cover(pix, area, cand[sl], jmin[cand[sl]], r_lo[sl], nx[sl], counts[sl], W * k)
            texels.append(t)
            barys.append(b)
            faces.append(fidx)
            start = stop
    if texels:
        sample = np.concatenate(texels)
        face = np.concatenate(faces)
        bary = np.concatenate(barys)
    else:
        sample = np.zeros(0, np.int64)
        face = np.zeros(0, np.int64)
        bary = np.zeros((0, 3))
    # one triangle per sample, the lowest index (no sort: a scatter-min over the band)
    band = (s1 - s0) * W * k
    local = sample - s0 * W * k
    winner = np.full(band, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(winner, local, face)
    keep = winner[local] == face
    # overlaps: samples strictly inside more than one triangle (not just on a shared edge)
    inner = (bary > 1e-7).all(axis=1)
    overlaps = int((np.bincount(local[inner], minlength=band) > 1).sum()) if len(sample) else 0
    local, face, bary = local[keep], face[keep], bary[keep]
    # sample (I, J) of the band's K-grid -> texel index in the whole image
    I = local // (W * k) + s0
    J = local % (W * k)
    texel = (I // k) * W + (J // k)
    return SampleTile(row0, row1, texel, face, bary, overlaps)


def _cover(pix, area, tri, j0, i0, nx, counts, row_len):
    """Candidate samples of the bounding boxes of `tri`; keep those inside.

    Returns flat sample index (I * W * k + J), barycentrics (n, 3), triangle index.
    """
    total = int(counts.sum())
    owner = np.repeat(np.arange(len(tri)), counts)
    # position of each candidate inside its triangle's box
    local = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(counts) - counts, counts)
    nxo = nx[owner]
    I = i0[owner] + local // nxo
    J = j0[owner] + local % nxo
    px = J + 0.5
    py = I + 0.5
    f = tri[owner]
    p = pix[f]  # (n, 3, 2)
    a = area[f]
    # edge functions: barycentric of corner c is the area opposite it over the total
    x0, y0 = p[:, 0, 0], p[:, 0, 1]
    x1, y1 = p[:, 1, 0], p[:, 1, 1]
    x2, y2 = p[:, 2, 0], p[:, 2, 1]
    w0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) / a
    w1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) / a
    w2 = 1.0 - w0 - w1
    inside = (w0 >= -_EDGE_EPS) & (w1 >= -_EDGE_EPS) & (w2 >= -_EDGE_EPS)
    bary = np.stack([w0[inside], w1[inside], w2[inside]], axis=1)
    bary = np.clip(bary, 0.0, 1.0)
    bary /= bary.sum(axis=1, keepdims=True)
    return I[inside] * row_len + J[inside], bary, f[inside]
