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
    out : (H, W, C) float32 filled image (a new array, or `image` itself when nothing was empty)
    padded : (H, W) bool texels that received a copied value
    """
    from scipy import ndimage

    H, W = filled.shape
    padded = np.zeros((H, W), dtype=bool)
    want = ~filled
    if not want.any():
        return image, padded  # nothing to fill: the input itself (never modified here)
    out = image.copy()
    if not filled.any():
        out[...] = np.asarray(background, dtype=image.dtype)
        return out, padded
    # work only inside the box of empty texels grown by the radius (plus must-fill texels)
    rows = np.flatnonzero(want.any(axis=1))
    cols = np.flatnonzero(want.any(axis=0))
    r0, r1 = max(0, rows[0] - radius - 1), min(H, rows[-1] + radius + 2)
    c0, c1 = max(0, cols[0] - radius - 1), min(W, cols[-1] + radius + 2)
    if must_fill is not None and must_fill.any():
        r0, r1, c0, c1 = 0, H, 0, W
    sub_want = want[r0:r1, c0:c1]
    dist, (ri, ci) = ndimage.distance_transform_edt(sub_want, return_indices=True)
    take = sub_want & (dist <= radius)
    if must_fill is not None:
        take |= sub_want & must_fill[r0:r1, c0:c1]
    sub = out[r0:r1, c0:c1]
    src = image[r0:r1, c0:c1]
    sub[sub_want] = np.asarray(background, dtype=image.dtype)
    sub[take] = src[ri[take], ci[take]]
    padded[r0:r1, c0:c1] = take
    return out, padded
