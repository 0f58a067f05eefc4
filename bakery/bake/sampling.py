"""Texture lookups shared by the colour bake and the preview: bilinear with repeat addressing,
and trilinear between the levels of a mip chain."""

from __future__ import annotations

import numpy as np


def _bilinear_flat(flat: np.ndarray, H, W, offset, uv: np.ndarray) -> np.ndarray:
    """Bilinear lookups in a flat (texels, C) array holding images of H x W texels starting at
    `offset` (scalars, or one per lookup), repeat addressing."""
    # wrap into [0, 1) first: then neighbours are at most one texel outside, fixed without %
    u = uv[:, 0] - np.floor(uv[:, 0])
    v = 1.0 - uv[:, 1]
    v = v - np.floor(v)
    x = (u * W - 0.5).astype(np.float32)
    y = (v * H - 0.5).astype(np.float32)
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[:, None]
    fy = (y - y0)[:, None]
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)
    c0 = np.where(x0 < 0, W - 1, x0)
    c1 = np.where(x0 + 1 >= W, 0, x0 + 1)
    ya = np.where(y0 < 0, H - 1, y0)
    yb = np.where(y0 + 1 >= H, 0, y0 + 1)
    r0, r1 = offset + ya * W, offset + yb * W
    top = np.take(flat, r0 + c0, axis=0) * (1 - fx) + np.take(flat, r0 + c1, axis=0) * fx
    bot = np.take(flat, r1 + c0, axis=0) * (1 - fx) + np.take(flat, r1 + c1, axis=0) * fx
    return top * (1 - fy) + bot * fy


def sample_bilinear(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear lookup with repeat addressing.

    texture : (H, W, C) row 0 at the top; uv : (n, 2) bottom-left origin, texel centres as in
    bakery.conventions. Returns (n, C).
    """
    H, W, C = texture.shape
    return _bilinear_flat(texture.reshape(H * W, C), H, W, 0, uv)


def sample_nearest(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """The texel whose area contains uv (repeat addressing): (n, C) float64."""
    H, W, _ = texture.shape
    j = np.floor(uv[:, 0] * W).astype(np.int64) % W
    i = np.floor((1.0 - uv[:, 1]) * H).astype(np.int64) % H
    return texture[i, j].astype(np.float64)


class MipAtlas:
    """Every level of a mip chain in one flat array, so a lookup at per-pixel levels is a handful
    of vectorized gathers instead of a loop over levels."""

    def __init__(self, levels: list[np.ndarray]):
        self.n = len(levels)
        self.C = levels[0].shape[2]
        self.h = np.array([lv.shape[0] for lv in levels], dtype=np.int64)
        self.w = np.array([lv.shape[1] for lv in levels], dtype=np.int64)
        self.offset = np.concatenate([[0], np.cumsum(self.h * self.w)[:-1]]).astype(np.int64)
        self.flat = np.concatenate([np.asarray(lv, dtype=np.float32).reshape(-1, self.C) for lv in levels])

    def bilinear(self, uv: np.ndarray, level: np.ndarray) -> np.ndarray:
        """Bilinear lookups (n, C) at integer levels (n,), repeat addressing."""
        return _bilinear_flat(self.flat, self.h[level], self.w[level], self.offset[level], uv)


def sample_trilinear(levels, uv: np.ndarray, lod: np.ndarray) -> np.ndarray:
    """Bilinear in the two levels around lod (n,) and linear between them (Williams 1983).

    levels : a MipAtlas, or a list of (h, w, C) levels."""
    atlas = levels if isinstance(levels, MipAtlas) else MipAtlas(levels)
    lod = np.clip(lod, 0.0, atlas.n - 1)
    lo = np.floor(lod).astype(np.int64)
    hi = np.minimum(lo + 1, atlas.n - 1)
    frac = (lod - lo)[:, None]
    a = atlas.bilinear(uv, lo)
    if not (frac > 0).any():
        return a
    return a * (1 - frac) + atlas.bilinear(uv, hi) * frac
