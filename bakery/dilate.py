"""Dilate: edge padding. Empty texels take the value of the nearest filled texel, so that
bilinear filtering and mips never mix the background into the charts.
"""

from __future__ import annotations

import numpy as np


def nearest_fill(
    image: np.ndarray,
    filled: np.ndarray,
    *,
    radius: int,
    must_fill: np.ndarray | None = None,
    background: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Fill empty texels from their nearest filled texel (Euclidean distance in texels).

    Parameters
    ----------
    image : (H, W, C) float32
    filled : (H, W) bool, texels that hold baked values
    radius : int
        Texels farther than this from any filled texel get `background` (0: no padding).
    must_fill : (H, W) bool, optional
        Texels filled whatever their distance (misses inside charts).
    background : (C,) or scalar value for texels left empty.

    Returns
    -------
    out : (H, W, C) float32 new image
    padded : (H, W) bool texels that received a copied value
    """
    from scipy import ndimage

    H, W = filled.shape
    out = np.empty_like(image)
    out[...] = np.asarray(background, dtype=image.dtype)
    out[filled] = image[filled]
    padded = np.zeros((H, W), dtype=bool)
    if not filled.any():
        return out, padded
    want = ~filled
    if must_fill is None:
        must_fill = np.zeros((H, W), dtype=bool)
    if not want.any():
        return out, padded
    dist, (ri, ci) = ndimage.distance_transform_edt(want, return_indices=True)
    take = want & ((dist <= radius) | must_fill)
    out[take] = image[ri[take], ci[take]]
    padded = take
    return out, padded
