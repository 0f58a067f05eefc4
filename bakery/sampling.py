"""Texture lookups shared by the colour bake and the preview: bilinear with repeat addressing,
and trilinear between the levels of a mip chain."""

from __future__ import annotations

import numpy as np


def sample_bilinear(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear lookup with repeat addressing.

    texture : (H, W, C) row 0 at the top; uv : (n, 2) bottom-left origin, texel centres as in
    bakery.conventions. Returns (n, C) float64.
    """
    H, W, C = texture.shape
    x = uv[:, 0] * W - 0.5
    y = (1.0 - uv[:, 1]) * H - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[:, None]
    fy = (y - y0)[:, None]
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)
    x1, y1 = (x0 + 1) % W, (y0 + 1) % H
    x0, y0 = x0 % W, y0 % H
    t = texture
    top = t[y0, x0] * (1 - fx) + t[y0, x1] * fx
    bot = t[y1, x0] * (1 - fx) + t[y1, x1] * fx
    return (top * (1 - fy) + bot * fy).astype(np.float64)


def sample_nearest(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """The texel whose area contains uv (repeat addressing): (n, C) float64."""
    H, W, _ = texture.shape
    j = np.floor(uv[:, 0] * W).astype(np.int64) % W
    i = np.floor((1.0 - uv[:, 1]) * H).astype(np.int64) % H
    return texture[i, j].astype(np.float64)


def sample_trilinear(levels: list[np.ndarray], uv: np.ndarray, lod: np.ndarray) -> np.ndarray:
    """Bilinear in the two levels around lod (n,) and linear between them (Williams 1983)."""
    lod = np.clip(lod, 0.0, len(levels) - 1)
    lo = np.floor(lod).astype(np.int64)
    frac = (lod - lo)[:, None]
    out = np.zeros((len(uv), levels[0].shape[2]))
    for level in np.unique(lo):
        sel = lo == level
        a = sample_bilinear(levels[level], uv[sel])
        nxt = min(level + 1, len(levels) - 1)
        b = sample_bilinear(levels[nxt], uv[sel]) if nxt != level else a
        out[sel] = a * (1 - frac[sel]) + b * frac[sel]
    return out
