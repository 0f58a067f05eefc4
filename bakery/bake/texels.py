"""Texel sampling: rasterize the low mesh in UV space.

Every texel is split into K x K sub-samples on a regular grid; the sample grid is just the
image at K times the resolution, so sample (I, J) sits at pixel (x, y) = ((J + 0.5) / K,
(I + 0.5) / K) and belongs to texel (I // K, J // K). A sample is covered by a triangle when
its barycentric coordinates are all >= 0 (a tiny tolerance closes cracks between
neighbouring triangles); when several triangles cover a sample (shared edges, overlapping
charts) the lowest triangle index wins, so the result is deterministic.

Covered samples come as runs: one per (triangle, sample row). Barycentrics are affine along a
row, so every attribute interpolated with them is `start + offset * step` along a run, from
two small per-run tables (:meth:`SampleTile.affine`, :meth:`SampleTile.at_samples`).

Work is done in bands of sample rows (tiles), so memory stays bounded at any resolution.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Iterator, Optional

import numpy as np

from bakery.conventions import uv_to_pixel

# barycentric tolerance (relative): closes floating-point cracks along shared edges
_EDGE_EPS = 1e-9


@dataclasses.dataclass(frozen=True)
class SampleTile:
    """Samples of one band of texel rows, as runs along sample rows (see :class:`Runs`).

    row0, row1 : texel rows [row0, row1) of the image this tile covers
    runs : the runs of the band (rows in the K-times sample grid)
    run : (n,) int64 run of each sample; offset : (n,) int64 its position along the run
    texel : (n,) int64 flat texel index in the whole image (row * W + col), in no particular order
    overlaps : samples that more than one triangle's interior covered
    overlap_faces : (k,) int64 the triangles involved in those overlaps (unique)
    overlapped : (n,) bool which of the samples they are, or None when there are none
    """

    row0: int
    row1: int
    runs: "Runs"
    run: np.ndarray
    offset: np.ndarray
    texel: np.ndarray
    overlaps: int
    overlap_faces: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))
    overlapped: Optional[np.ndarray] = None

    @functools.cached_property
    def face(self) -> np.ndarray:
        """(n,) int64 low-mesh triangle of each sample."""
        return self.runs.tri[self.run]

    @functools.cached_property
    def bary(self) -> np.ndarray:
        """(n, 3) float64 barycentric coordinates of each sample in its triangle."""
        return self.runs.bary(self.run, self.offset)

    def affine(self, corner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-corner attributes (F, 3, k) as (start, step) (S, k) along each run."""
        c = corner[self.runs.tri]
        return np.einsum("sc,sck->sk", self.runs.first, c), np.einsum("sc,sck->sk", self.runs.step, c)

    def at_samples(self, start: np.ndarray, step: np.ndarray, which: np.ndarray | None = None) -> np.ndarray:
        """Affine attributes (from :meth:`affine`) at the samples (or at samples[which]), components
        first: (k, n) float64, each component a contiguous row."""
        run, offset = (self.run, self.offset) if which is None else (self.run[which], self.offset[which])
        offset = offset.astype(np.float64)
        start_t, step_t = np.ascontiguousarray(start.T), np.ascontiguousarray(step.T)
        out = np.empty((start_t.shape[0], len(run)))
        for c in range(len(out)):  # a handful of components, each a pass over the samples
            np.take(start_t[c], run, out=out[c])
            out[c] += offset * np.take(step_t[c], run)
        return out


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

    def runs(self, s0: int, s1: int) -> "Runs":
        """The covered pixels of rows [s0, s1) as runs: one per (triangle, row) where the row's
        centre line crosses the triangle."""
        hi = np.searchsorted(self._t_imin, s1, side="left")
        cand = self.tris[:hi][self._t_imax[:hi] >= s0]
        return _runs(self.pix, self.area, cand, self.jmin, self.jmax, self.imin, self.imax, s0, s1)

    def scan(self, s0: int, s1: int, budget: int = 1 << 20) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every (pixel, triangle) pair of rows [s0, s1) whose pixel centre is inside the triangle.

        Returns flat pixel index (row * W + col) (n,), triangle (n,), barycentrics (n, 3);
        a pixel covered by several triangles appears once per triangle. Runs are expanded in
        chunks of at most about `budget` pixels.
        """
        r = self.runs(s0, s1)
        pixels, faces, barys = [], [], []
        csum = np.cumsum(r.count)
        start = 0
        while start < len(r.tri):
            done = csum[start - 1] if start else 0
            stop = max(int(np.searchsorted(csum, done + budget, side="right")), start + 1)
            run, offset = _expand(r.count[start:stop])
            run += start
            pixels.append(r.row[run] * self.W + r.j0[run] + offset)
            faces.append(r.tri[run])
            barys.append(r.bary(run, offset))
            start = stop
        if pixels:
            return np.concatenate(pixels), np.concatenate(faces), np.concatenate(barys)
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3))


@dataclasses.dataclass(frozen=True)
class Runs:
    """Covered pixels as runs along rows. Barycentrics are affine along a row, so they (and any
    attribute interpolated with them) are `first + offset * step` along a run.

    tri, row, j0, count : (S,) int64 triangle, pixel row, first column and length of each run
    first : (S, 3) float64 barycentrics at the run's first pixel centre
    step : (S, 3) float64 their change from one pixel to the next
    """

    tri: np.ndarray
    row: np.ndarray
    j0: np.ndarray
    count: np.ndarray
    first: np.ndarray
    step: np.ndarray

    def bary(self, run: np.ndarray, offset: np.ndarray) -> np.ndarray:
        """(n, 3) barycentrics of pixels given as (run, offset), clamped into the triangle."""
        w = np.take(self.first, run, axis=0)
        w += offset[:, None] * np.take(self.step, run, axis=0)
        np.clip(w, 0.0, 1.0, out=w)
        w /= w.sum(axis=1, keepdims=True)
        return w


def _expand(count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(run, offset) of every pixel of runs with these lengths: run index and position in it."""
    n = int(count.sum())
    run = np.repeat(np.arange(len(count)), count)
    offset = np.arange(n)
    offset -= np.repeat(np.cumsum(count) - count, count)
    return run, offset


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
        runs = self.scanner.runs(s0, s1)
        run, offset = _expand(runs.count)
        return _dedup_band(runs, run, offset, s0, s1, self.W, k, row0, row1)


def iter_tiles(uv_tri, height, width, *, supersample=1, max_samples=1 << 20, usable=None) -> Iterator[SampleTile]:
    """Yield the covered samples band by band (see :class:`UVRaster` for the parameters)."""
    r = UVRaster(uv_tri, height, width, supersample=supersample, max_samples=max_samples, usable=usable)
    for row0, row1 in r.bands:
        yield r.rasterize(row0, row1)


def _runs(pix, area, cand, jmin, jmax, imin, imax, s0, s1) -> Runs:
    """Scanline rasterization of the candidate triangles over pixel rows [s0, s1): one run per
    (triangle, row) whose centre line is inside the triangle."""
    if not cand.size:
        e = np.zeros(0, np.int64)
        return Runs(e, e, e, e, np.zeros((0, 3)), np.zeros((0, 3)))
    r_lo = np.maximum(imin[cand], s0)
    r_hi = np.minimum(imax[cand], s1 - 1)
    ny = r_hi - r_lo + 1
    tri = np.repeat(cand, ny)
    first = np.repeat(np.cumsum(ny) - ny, ny)
    I = np.repeat(r_lo, ny) + (np.arange(len(tri)) - first)
    j0, j1, base, slope = _spans(pix, area, tri, I + 0.5, jmin, jmax)
    count = j1 - j0 + 1
    keep = count > 0
    tri, I, j0, count, base, slope = tri[keep], I[keep], j0[keep], count[keep], base[keep], slope[keep]
    # barycentrics are affine along the row: w = base + slope * (x - x0)
    at_j0 = base + slope * ((j0 + 0.5) - pix[tri, 0, 0])[:, None]
    return Runs(tri, I, j0, count, at_j0, slope)


def _dedup_band(runs, run, offset, s0, s1, W, k, row0, row1) -> SampleTile:
    """One triangle per sample, the lowest index (no sort: a scatter-min over the band)."""
    row_len = W * k
    band = (s1 - s0) * row_len
    local = offset + ((runs.row - s0) * row_len + runs.j0)[run]
    overlaps = 0
    overlap_faces = np.zeros(0, np.int64)
    overlapped = None
    if _runs_overlap(runs, row_len):
        hits = np.bincount(local, minlength=band)
        dup = np.flatnonzero(hits[local] > 1)
        face = runs.tri[run[dup]]
        winner = np.full(band, np.iinfo(np.int64).max, dtype=np.int64)
        np.minimum.at(winner, local[dup], face)
        keep = np.ones(len(local), bool)
        keep[dup] = winner[local[dup]] == face
        # overlaps: samples strictly inside more than one triangle (not just on a shared edge)
        inner = (runs.bary(run[dup], offset[dup]) > 1e-7).all(axis=1)
        n_inner = np.bincount(local[dup[inner]], minlength=band)
        overlaps = int((n_inner > 1).sum())
        if overlaps:
            overlap_faces = np.unique(face[inner & (n_inner[local[dup]] > 1)])
        run, offset, local = run[keep], offset[keep], local[keep]
        if overlaps:
            overlapped = n_inner[local] > 1
    if k == 1:
        texel = local + s0 * row_len
    else:
        # sample (I, J) of the K-grid -> texel (I // K, J // K) of the whole image
        texel = ((runs.row // k) * W)[run] + (runs.j0[run] + offset) // k
    return SampleTile(row0, row1, runs, run, offset, texel, overlaps, overlap_faces, overlapped)


def _runs_overlap(runs: Runs, row_len: int) -> bool:
    """Whether any two runs of the same row share a pixel."""
    if len(runs.tri) < 2:
        return False
    order = np.lexsort((runs.j0, runs.row))
    key = runs.row[order] * (row_len + 2)
    ends = np.maximum.accumulate(key + runs.j0[order] + runs.count[order] - 1)
    return bool((key[1:] + runs.j0[order][1:] <= ends[:-1]).any())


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
