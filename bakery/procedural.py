"""Procedural solid textures: Perlin's improved gradient noise (2002) and turbulence.

Evaluated at 3D points in object space; deterministic for a given seed.
"""

from __future__ import annotations

import numpy as np

# the 12 edge directions of a cube (plus 4 repeats), Perlin's improved-noise gradient set
_GRAD = np.array(
    [[1, 1, 0], [-1, 1, 0], [1, -1, 0], [-1, -1, 0], [1, 0, 1], [-1, 0, 1], [1, 0, -1], [-1, 0, -1],
     [0, 1, 1], [0, -1, 1], [0, 1, -1], [0, -1, -1], [1, 1, 0], [0, -1, 1], [-1, 1, 0], [0, -1, -1]],
    dtype=np.float64,
)


def _permutation(seed: int) -> np.ndarray:
    p = np.random.default_rng(seed).permutation(256)
    return np.concatenate([p, p]).astype(np.int64)


def _fade(t: np.ndarray) -> np.ndarray:
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def perlin(points: np.ndarray, *, seed: int = 0) -> np.ndarray:
    """Gradient noise in about [-1, 1] at points (n, 3) float64; returns (n,) float64."""
    p = np.asarray(points, dtype=np.float64)
    perm = _permutation(seed)
    cell = np.floor(p)
    f = p - cell
    c = cell.astype(np.int64) & 255
    u = _fade(f)
    out = np.zeros(len(p))
    # trilinear blend of the 8 corner gradients dotted with the offsets
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                h = perm[perm[perm[c[:, 0] + dx] + c[:, 1] + dy] + c[:, 2] + dz] & 15
                g = _GRAD[h]
                off = f - np.array([dx, dy, dz], dtype=np.float64)
                dot = np.einsum("ij,ij->i", g, off)
                wx = u[:, 0] if dx else 1.0 - u[:, 0]
                wy = u[:, 1] if dy else 1.0 - u[:, 1]
                wz = u[:, 2] if dz else 1.0 - u[:, 2]
                out += wx * wy * wz * dot
    return out


def _octaves(points: np.ndarray, octaves: int, seed: int, fold) -> np.ndarray:
    """Sum over octaves i of fold(noise(2^i x)) / 2^i."""
    p = np.asarray(points, dtype=np.float64)
    out = np.zeros(len(p))
    for i in range(octaves):
        s = float(2**i)
        out += fold(perlin(p * s, seed=seed)) / s
    return out


def turbulence(points: np.ndarray, *, octaves: int = 4, seed: int = 0) -> np.ndarray:
    """Sum over octaves i of |noise(2^i x)| / 2^i, (n,) float64."""
    return _octaves(points, octaves, seed, np.abs)


def fbm(points: np.ndarray, *, octaves: int = 4, seed: int = 0) -> np.ndarray:
    """Signed fractal noise: sum of noise(2^i x) / 2^i, (n,) float64."""
    return _octaves(points, octaves, seed, lambda n: n)
