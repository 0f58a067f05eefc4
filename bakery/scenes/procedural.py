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


def _ramp(t: np.ndarray, colors: np.ndarray) -> np.ndarray:
    """Piecewise-linear colour table: t (n,) in [0, 1] -> (n, 3) between the rows of colors."""
    t = np.clip(t, 0.0, 1.0) * (len(colors) - 1)
    i = np.minimum(np.floor(t).astype(np.int64), len(colors) - 2)
    f = (t - i)[:, None]
    return colors[i] * (1 - f) + colors[i + 1] * f


def _linear(srgb) -> np.ndarray:
    c = np.asarray(srgb, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


MARBLE = _linear([[0.93, 0.92, 0.90], [0.80, 0.78, 0.76], [0.35, 0.33, 0.36], [0.12, 0.11, 0.13]])
WOOD = _linear([[0.87, 0.67, 0.43], [0.74, 0.52, 0.30], [0.55, 0.35, 0.18], [0.40, 0.24, 0.12]])


def solid_color(name: str, points: np.ndarray, *, frequency: float = 4.0, amplitude: float = 2.0,
                phase: float = 0.0, seed: int = 0, octaves: int = 4) -> np.ndarray:
    """A solid (3D) texture at object-space points (n, 3): linear RGB (n, 3) in [0, 1].

    perlin : grey 0.5 + 0.5 noise(f p)
    turbulence : grey sum |noise(2^i f p)| / 2^i
    marble : t = sin(f x + phase + amplitude turbulence(f p)), through a marble colour table
    wood : rings r = f sqrt(x^2 + y^2) + amplitude noise(f p) + phase / 2 pi; the fraction of r
        through a wood colour table
    """
    p = np.asarray(points, dtype=np.float64) * frequency
    if name == "perlin":
        g = np.clip(0.5 + 0.5 * perlin(p, seed=seed), 0, 1)
        return np.repeat(g[:, None], 3, axis=1)
    if name == "turbulence":
        g = np.clip(turbulence(p, octaves=octaves, seed=seed), 0, 1)
        return np.repeat(g[:, None], 3, axis=1)
    if name == "marble":
        t = np.sin(p[:, 0] + phase + amplitude * turbulence(p, octaves=octaves, seed=seed))
        return _ramp(0.5 + 0.5 * t, MARBLE)
    if name == "wood":
        r = np.sqrt(p[:, 0] ** 2 + p[:, 1] ** 2) + 0.1 * amplitude * perlin(p, seed=seed) + phase / (2 * np.pi)
        frac = r - np.floor(r)
        return _ramp(frac, WOOD)
    raise ValueError(f"unknown solid texture {name!r}")
