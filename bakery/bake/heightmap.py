"""Normal maps from height images by finite differences (the lecture's "mode 1").

The gradient is taken with a central difference, Sobel or Scharr kernel, in world units: the
image width spans `world_size` units, so a texel is world_size / W wide (texels are square).
Rows run down the image while v runs up, so dh/dv = -dh/drow. The tangent-space normal of
the surface z = strength * h(u, v) is normalize(-dh/du, -dh/dv, 1) scaled by strength.
"""

from __future__ import annotations

import enum

import numpy as np


class Kernel(enum.Enum):
    CENTRAL = "central"  # (h[x+1] - h[x-1]) / 2
    SOBEL = "sobel"  # 3x3, smoothing weights 1 2 1, / 8
    SCHARR = "scharr"  # 3x3, smoothing weights 3 10 3, / 32


_SMOOTH = {Kernel.CENTRAL: np.array([0.0, 1.0, 0.0]), Kernel.SOBEL: np.array([1.0, 2.0, 1.0]) / 4,
           Kernel.SCHARR: np.array([3.0, 10.0, 3.0]) / 16}


def _shift(a: np.ndarray, dy: int, dx: int, wrap: bool) -> np.ndarray:
    """a[i + dy, j + dx] with periodic (wrap) or clamped (edge) borders."""
    if wrap:
        return np.roll(a, (-dy, -dx), axis=(0, 1))
    H, W = a.shape
    rows = np.clip(np.arange(H) + dy, 0, H - 1)
    cols = np.clip(np.arange(W) + dx, 0, W - 1)
    return a[rows][:, cols]


def gradient(height: np.ndarray, kernel: Kernel = Kernel.CENTRAL, *, wrap: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(dh/dcol, dh/drow) per texel, in height units per texel, float64 (H, W) each."""
    h = np.asarray(height, dtype=np.float64)
    s = _SMOOTH[kernel]
    # derivative along x smoothed along y, and the transpose
    dx = sum(s[k] * (_shift(h, k - 1, 1, wrap) - _shift(h, k - 1, -1, wrap)) for k in range(3) if s[k]) / 2.0
    dy = sum(s[k] * (_shift(h, 1, k - 1, wrap) - _shift(h, -1, k - 1, wrap)) for k in range(3) if s[k]) / 2.0
    return dx, dy


def height_to_normal(height: np.ndarray, *, kernel: Kernel = Kernel.CENTRAL, strength: float = 1.0,
                     world_size: float = 1.0, wrap: bool = False) -> np.ndarray:
    """Tangent-space unit normals (H, W, 3) float32 of a height image (H, W) in world units.

    strength scales the heights; world_size is the world width the image spans.
    """
    h = np.asarray(height, dtype=np.float64)
    H, W = h.shape
    texel = world_size / W
    dcol, drow = gradient(h, kernel, wrap=wrap)
    du = strength * dcol / texel
    dv = -strength * drow / texel  # v grows up the image
    n = np.stack([-du, -dv, np.ones_like(du)], axis=-1)
    return (n / np.linalg.norm(n, axis=-1, keepdims=True)).astype(np.float32)
