"""Dilate: edge padding. Empty texels take the value of the nearest filled texel, so that
bilinear filtering and mips never mix the background into the charts.
"""

from __future__ import annotations

import numpy as np


class FillPlan:
    """Which empty texels take which filled texel's value: computed once per coverage mask
    (one distance transform), applied to every map of the bake.

    filled : (H, W) bool texels that hold baked values; radius : texels farther than this from
    any filled texel get the background (0: no padding); must_fill : (H, W) bool, optional,
    texels filled whatever their distance (misses inside charts).
    """

    def __init__(self, filled: np.ndarray, *, radius: int, must_fill: np.ndarray | None = None):
        H, W = filled.shape
        self.padded = np.zeros((H, W), dtype=bool)  # texels that receive a copied value
        want = ~filled
        self.empty = not want.any()
        self.nothing_filled = not filled.any()
        if self.empty or self.nothing_filled:
            return
        from scipy import ndimage

        # work only inside the box of empty texels grown by the radius (plus must-fill texels)
        rows = np.flatnonzero(want.any(axis=1))
        cols = np.flatnonzero(want.any(axis=0))
        r0, r1 = max(0, rows[0] - radius - 1), min(H, rows[-1] + radius + 2)
        c0, c1 = max(0, cols[0] - radius - 1), min(W, cols[-1] + radius + 2)
        if must_fill is not None and must_fill.any():
            r0, r1, c0, c1 = 0, H, 0, W
        self.box = (slice(r0, r1), slice(c0, c1))
        self.want = want[self.box]
        dist, (ri, ci) = ndimage.distance_transform_edt(self.want, return_indices=True)
        take = self.want & (dist <= radius)
        if must_fill is not None:
            take |= self.want & must_fill[self.box]
        self.take = take
        self.src = (ri[take], ci[take])
        self.padded[self.box] = take

    def apply(self, image: np.ndarray, background: np.ndarray | float = 0.0) -> np.ndarray:
        """(H, W, C) float32 image filled (a new array, or `image` itself when nothing was empty)."""
        if self.empty:
            return image  # nothing to fill: the input itself (never modified here)
        out = image.copy()
        if self.nothing_filled:
            out[...] = np.asarray(background, dtype=image.dtype)
            return out
        sub = out[self.box]
        sub[self.want] = np.asarray(background, dtype=image.dtype)
        sub[self.take] = image[self.box][self.src]
        return out
