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
    texel : (n,) int64 flat texel index in the whole image (row * W + col)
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


def iter_tiles(
    uv_tri: np.ndarray,
    height: int,
    width: int,
    *,
    supersample: int = 1,
    max_samples: int = 1 << 21,
    usable: np.ndarray | None = None,
) -> Iterator[SampleTile]:
    """Yield the covered samples band by band.

    Parameters
    ----------
    uv_tri : (F, 3, 2) float
        UVs of each triangle's corners.
    height, width : int
        Image size in texels.
    supersample : int
        K, samples per texel along each axis (K * K per texel).
    max_samples : int
        Upper bound on candidate samples held at once (sets the band height).
    usable : (F,) bool, optional
        Triangles that may be rasterized (others, e.g. zero UV area, are skipped).
    """
    k = int(supersample)
    H, W = int(height), int(width)
    pix = triangle_pixel_coords(np.asarray(uv_tri, dtype=np.float64), H, W, k)
    F = pix.shape[0]
    ok = np.ones(F, dtype=bool) if usable is None else np.asarray(usable, dtype=bool).copy()
    x, y = pix[..., 0], pix[..., 1]
    # sample centres J + 0.5 inside [min, max]: J from ceil(min - 0.5) to floor(max - 0.5)
    jmin = np.clip(np.ceil(x.min(axis=1) - 0.5), 0, W * k).astype(np.int64)
    jmax = np.clip(np.floor(x.max(axis=1) - 0.5), -1, W * k - 1).astype(np.int64)
    imin = np.clip(np.ceil(y.min(axis=1) - 0.5), 0, H * k).astype(np.int64)
    imax = np.clip(np.floor(y.max(axis=1) - 0.5), -1, H * k - 1).astype(np.int64)
    ok &= (jmax >= jmin) & (imax >= imin)
    # signed doubled area in pixel space; mirrored charts are negative
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    ok &= np.abs(area) > 0
    tris = np.flatnonzero(ok)
    # texel rows per band so that one band's samples fit the budget
    rows_per_tile = max(1, max_samples // max(1, W * k * k))
    order = np.argsort(imin[tris], kind="stable")
    tris = tris[order]
    t_imin, t_imax = imin[tris], imax[tris]
    for row0 in range(0, H, rows_per_tile):
        row1 = min(H, row0 + rows_per_tile)
        s0, s1 = row0 * k, row1 * k  # sample rows of this band
        # triangles whose row span meets the band
        hi = np.searchsorted(t_imin, s1, side="left")
        cand = tris[:hi][t_imax[:hi] >= s0]
        yield _rasterize_band(pix, area, cand, jmin, jmax, imin, imax, s0, s1, W, k, row0, row1, max_samples)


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
    # one triangle per sample: sort by (sample, face), keep the first
    order = np.lexsort((face, sample))
    sample, face, bary = sample[order], face[order], bary[order]
    first = np.ones(len(sample), dtype=bool)
    first[1:] = sample[1:] != sample[:-1]
    # overlaps: a sample strictly inside more than one triangle (not a shared edge)
    inner = (bary > 1e-7).all(axis=1)
    if len(sample):
        n_inner = np.bincount(np.cumsum(first) - 1, weights=inner)
        overlaps = int((n_inner > 1).sum())
    else:
        overlaps = 0
    sample, face, bary = sample[first], face[first], bary[first]
    # sample index (I, J) in the K-grid -> texel index in the image
    I = sample // (W * k)
    J = sample % (W * k)
    texel = (I // k) * W + (J // k)
    order = np.argsort(texel, kind="stable")
    return SampleTile(row0, row1, texel[order], face[order], bary[order], overlaps)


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
