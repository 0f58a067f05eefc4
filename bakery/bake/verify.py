"""Checking a bake by numbers: decode a tangent-space map with a low's own frames at every
texel, as a renderer would, to compare with known normals."""

from __future__ import annotations

import dataclasses

import numpy as np

from bakery.bake.encode import decode
from bakery.bake.tangents import mesh_tangents
from bakery.bake.texels import interpolate as _interp
from bakery.bake.texels import iter_tiles
from bakery.mesh import Mesh


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles in degrees between vectors along the last axis (..., 3), any length: atan2 of the
    cross and dot products, exact down to identical vectors (arccos of the dot is not, near 0)."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))


@dataclasses.dataclass(frozen=True)
class TexelFrames:
    """The low's interpolants at each covered texel centre (n texels).

    texel : (n,) flat texel index; position, normal (unit), tangent : (n, 3); sign : (n,)
    normal_raw : (n, 3) the interpolated, unnormalized normal the decode uses
    face : (n,) the low triangle at each texel centre; bary : (n, 3) its barycentrics there
    """

    texel: np.ndarray
    position: np.ndarray
    normal: np.ndarray
    normal_raw: np.ndarray
    tangent: np.ndarray
    sign: np.ndarray
    face: np.ndarray
    bary: np.ndarray


def texel_frames(low: Mesh, height: int, width: int) -> TexelFrames:
    """Positions and MikkTSpace frames of a low (with normals and UVs) at its texel centres."""
    frames = mesh_tangents(low)
    tiles = list(iter_tiles(low.uv[low.faces], height, width))
    texel = np.concatenate([t.texel for t in tiles])
    face = np.concatenate([t.face for t in tiles])
    bary = np.concatenate([t.bary for t in tiles])
    P = _interp(low.vertices[low.faces], face, bary)
    N = _interp(low.normals[low.faces], face, bary)
    T = _interp(frames.tangent, face, bary)
    s = np.where(_interp(frames.sign[:, :, None], face, bary)[:, 0] >= 0, 1.0, -1.0)
    return TexelFrames(texel, P, N / np.linalg.norm(N, axis=1, keepdims=True), N, T, s, face, bary)


def decode_map(frames: TexelFrames, tangent_space: np.ndarray) -> np.ndarray:
    """World normals (n, 3) of a tangent-space map (H, W, 3) (vectors, not colours) at the texels."""
    c = tangent_space.reshape(-1, 3)[frames.texel].astype(np.float64)
    return decode(c, frames.normal_raw, frames.tangent, frames.sign)


def flat_map(frames: TexelFrames) -> np.ndarray:
    """World normals of a flat map (0, 0, 1) everywhere: the low's own shading normals."""
    return decode(np.tile([0.0, 0.0, 1.0], (len(frames.texel), 1)), frames.normal_raw, frames.tangent, frames.sign)


@dataclasses.dataclass(frozen=True)
class Projection:
    """An analytic bake's rays at the texel centres (n texels): unit directions (n, 3) (outward),
    the signed distance t (n,) along them to the surface, and its normals there (n, 3)."""

    frames: TexelFrames
    dirs: np.ndarray
    t: np.ndarray
    normal: np.ndarray


def smooth_projection(low: Mesh, surface, height: int, width: int) -> Projection:
    """The smooth-normal bake done analytically: from each texel centre of the low, the ray
    inward along the interpolated smooth normal (raysource.smooth_corner_normals), met with a
    surface that knows its exact ``intersect(origins, dirs) -> t`` and ``normal(points)``
    (scenes.RoundedBox)."""
    from bakery.bake.raysource import smooth_corner_normals

    fr = texel_frames(low, height, width)
    s = _interp(smooth_corner_normals(low), fr.face, fr.bary)
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    t = surface.intersect(fr.position, -s)
    return Projection(fr, s, -t, surface.normal(fr.position - t[:, None] * s))
