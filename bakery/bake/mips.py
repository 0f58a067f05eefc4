"""Mip chains that are right for the data they hold.

Levels go down to 1x1, each max(1, floor(n / 2)) of the one above (1 + floor(log2(max(H, W)))
levels), with an exact box filter: a texel of level l+1 averages the region of level l it
covers, with fractional weights where the size was odd. Every level is coverage-weighted:
texels outside the charts (weight 0) contribute nothing, and a texel's coverage is carried to
the next level, so the background never bleeds into a chart at any level. Empty texels of
each level are then padded from the charts.

Per kind: colour is averaged in linear light (sRGB decoded, averaged, encoded); heights and
bump are averaged; normal maps are averaged as vectors and renormalized, the lost length
(1 on a flat region, less where normals vary) optionally kept per texel: a Toksvig factor
source, length = |mean n|, from which roughness can be widened (Toksvig 2005).
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np

from bakery.bake.dilate import FillPlan


class MipKind(enum.Enum):
    NORMAL = "normal"
    HEIGHT = "height"
    COLOR = "color"
    BUMP = "bump"
    ID = "id"  # flat colours (labels): each texel takes its footprint's most common colour


def level_sizes(height: int, width: int) -> list[tuple[int, int]]:
    """(H, W) of every level, level 0 first, down to 1 x 1."""
    sizes = [(int(height), int(width))]
    while sizes[-1] != (1, 1):
        h, w = sizes[-1]
        sizes.append((max(1, h // 2), max(1, w // 2)))
    return sizes


def _box_matrix(n_src: int, n_dst: int):
    """Sparse (n_dst, n_src) box filter: dst i averages src interval [i r, (i + 1) r), r = n_src / n_dst."""
    from scipy.sparse import csr_matrix

    r = n_src / n_dst
    i = np.arange(n_dst)
    lo, hi = i * r, (i + 1) * r
    first = np.floor(lo).astype(np.int64)
    taps = int(np.ceil(r)) + 1
    rows, cols, vals = [], [], []
    for k in range(taps):
        j = first + k
        overlap = np.minimum(hi, j + 1) - np.maximum(lo, j)
        ok = (overlap > 1e-12) & (j < n_src)
        rows.append(i[ok])
        cols.append(j[ok])
        vals.append(overlap[ok] / r)
    return csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_dst, n_src))


def _box_apply(n_src: int, n_dst: int, x: np.ndarray) -> np.ndarray:
    """_box_matrix(n_src, n_dst) @ x for x (n_src, m) float64. Halving (the power-of-two
    chains) and the identity are done directly, in the sparse product's own arithmetic (each
    row summed from 0 in column order: 0 + 0.5 a + 0.5 b), so the values are the same."""
    if n_src == n_dst:
        return x + 0.0
    if n_src == 2 * n_dst:
        return (0.0 + 0.5 * x[0::2]) + 0.5 * x[1::2]
    return _box_matrix(n_src, n_dst) @ x


def downsample(values: np.ndarray, weight: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Coverage-weighted box downsampling.

    values : (H, W, C) float, weight : (H, W) float in [0, 1]; size : (h, w) of the result.
    Returns (values (h, w, C) float64 averaged over covered area only, 0 where uncovered;
    weight (h, w) the covered fraction).
    """
    H, W, C = values.shape
    h, w = size
    if H in (h, 2 * h) and W in (w, 2 * w) and weight.min() == 1.0 == weight.max():
        # all covered, halving or copying: the weights multiply by 1 and the coverage stays 1
        # (0 + 0.5 + 0.5), so the general formula below reduces to the sums themselves, exactly
        t = _box_apply(H, h, np.asarray(values, dtype=np.float64).reshape(H, W * C)).reshape(h, W, C)
        num = _box_apply(W, w, t.transpose(1, 0, 2).reshape(W, h * C)).reshape(w, h, C).transpose(1, 0, 2)
        return np.ascontiguousarray(num), np.ones((h, w))
    wv = values.astype(np.float64) * weight[:, :, None]
    # rows, then columns: (h, W*C) then (h, w, C)
    t = _box_apply(H, h, wv.reshape(H, W * C)).reshape(h, W, C)
    num = _box_apply(W, w, t.transpose(1, 0, 2).reshape(W, h * C)).reshape(w, h, C).transpose(1, 0, 2)
    den = _box_apply(W, w, _box_apply(H, h, weight.astype(np.float64)).T)
    den = den.T
    out = np.where(den[:, :, None] > 1e-12, num / np.where(den > 1e-12, den, 1.0)[:, :, None], 0.0)
    return out, den


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


@dataclasses.dataclass(frozen=True)
class MipLevel:
    """One level: data (h, w, C) float32 in the kind's file encoding (colours sRGB, normals as
    unit vectors), coverage (h, w) the covered fraction, and for normal maps with variance,
    length (h, w) = |mean of the normals| (1: no variation)."""

    data: np.ndarray
    coverage: np.ndarray
    length: np.ndarray | None = None


def build_chain(image: np.ndarray, coverage: np.ndarray | None, kind: MipKind, *, padding: int = 16,
                normal_variance: bool = False, levels: int | None = None) -> list[MipLevel]:
    """The mip chain of a map.

    image : (H, W, C) float32: unit tangent-space vectors for NORMAL, sRGB colour in [0, 1] for
        COLOR, values for HEIGHT / BUMP.
    coverage : (H, W) bool or float, texels inside charts (None: all).
    padding : texels of padding written around the charts of every level.
    levels : how many levels (default: all, down to 1 x 1).
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 2:
        img = img[:, :, None]
    H, W, _ = img.shape
    cov = np.ones((H, W)) if coverage is None else np.asarray(coverage, dtype=np.float64)
    sizes = level_sizes(H, W)[: levels or None]
    if kind is MipKind.ID:
        return _label_chain(img, cov, sizes, padding)
    # the filtered quantity: linear light for colour, vectors for normals
    work = srgb_to_linear(img) if kind is MipKind.COLOR else img
    out = [_finish(work, cov, kind, padding, normal_variance)]
    for size in sizes[1:]:
        # the raw averages go on down the chain; only the written level is renormalized / encoded
        work, cov = downsample(work, cov, size)
        out.append(_finish(work, cov, kind, padding, normal_variance))
    return out


def _finish(work, cov, kind, padding, variance):
    """Encode one level for its kind and pad its empty texels."""
    length = None
    data = work
    if kind is MipKind.NORMAL:
        L = np.linalg.norm(work, axis=2)
        data = np.where(L[:, :, None] > 1e-12, work / np.where(L > 1e-12, L, 1.0)[:, :, None], [0.0, 0.0, 1.0])
        length = np.clip(L, 0.0, 1.0) if variance else None
    elif kind is MipKind.COLOR:
        data = linear_to_srgb(work)
    covered = cov > 1e-12
    background = np.array([0.0, 0.0, 1.0]) if kind is MipKind.NORMAL else 0.0
    plan = FillPlan(covered, radius=padding)
    filled = plan.apply(data.astype(np.float32), background)
    if length is not None:
        length = plan.apply(length.astype(np.float32)[:, :, None], 1.0)[:, :, 0]
    return MipLevel(data=filled, coverage=cov.astype(np.float32), length=length)


def _label_chain(img: np.ndarray, cov: np.ndarray, sizes, padding: int) -> list[MipLevel]:
    """The chain of a map of flat colours: each level's texel takes the colour that covers most
    of its footprint in the level above (coverage-weighted), never a blend of two."""
    colors, labels = np.unique(img.reshape(-1, img.shape[2]), axis=0, return_inverse=True)
    labels = labels.reshape(cov.shape)
    out = []
    for k, size in enumerate(sizes):
        if k:
            labels, cov = _majority(labels, cov, size)
        data = colors[labels].astype(np.float32)
        filled = FillPlan(cov > 1e-12, radius=padding).apply(data, 0.0)
        out.append(MipLevel(data=filled, coverage=cov.astype(np.float32)))
    return out


def _majority(labels: np.ndarray, cov: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(h, w) labels: of the source texels each destination texel's footprint holds (row i to
    i h // H, column j to j w // W), the label with the most coverage (ties: the smaller label);
    and the covered fraction (downsample's)."""
    H, W = labels.shape
    h, w = size
    block = ((np.arange(H) * h // H)[:, None] * w + (np.arange(W) * w // W)[None, :]).reshape(-1)
    weight = cov.reshape(-1)
    lab = labels.reshape(-1).astype(np.int64)
    n = int(lab.max()) + 1 if lab.size else 1
    keep = weight > 1e-12
    key = block[keep] * n + lab[keep]
    uniq, inv = np.unique(key, return_inverse=True)
    votes = np.bincount(inv, weights=weight[keep])
    b, l = np.divmod(uniq, n)
    order = np.lexsort((l, -votes, b))  # per block: most votes first, then the smaller label
    first = order[np.r_[True, b[order][1:] != b[order][:-1]]]
    out = np.zeros(h * w, np.int64)
    out[b[first]] = l[first]
    # the covered fraction over the same footprints
    den = np.bincount(block, weights=weight, minlength=h * w) / np.maximum(np.bincount(block, minlength=h * w), 1)
    return out.reshape(h, w), den.reshape(h, w)


def padding_levels(padding: int) -> int:
    """Levels whose texels stay clear of the background when an engine builds mips from level 0
    padded by `padding` texels: 1 + floor(log2(padding))."""
    return 1 + int(np.floor(np.log2(padding))) if padding >= 1 else 0
