"""Cameras: look-at view matrices, perspective projection, orbit views around a mesh."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Camera:
    """A pinhole camera. eye, target, up : (3,) world; fov : vertical field of view, degrees;
    near / far : clip distances (None: from the scene's bounds)."""

    eye: tuple
    target: tuple
    up: tuple = (0.0, 1.0, 0.0)
    fov: float = 35.0
    near: float | None = None
    far: float | None = None

    def view(self) -> np.ndarray:
        """World -> camera (4, 4): the camera looks down -z, +y up (OpenGL)."""
        eye, target, up = (np.asarray(a, dtype=np.float64) for a in (self.eye, self.target, self.up))
        f = target - eye
        f /= np.linalg.norm(f)
        r = np.cross(f, up)
        if np.linalg.norm(r) < 1e-12:  # up parallel to the view direction: pick another up
            r = np.cross(f, [1.0, 0.0, 0.0] if abs(f[0]) < 0.9 else [0.0, 0.0, 1.0])
        r /= np.linalg.norm(r)
        u = np.cross(r, f)
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = r, u, -f
        m[:3, 3] = -m[:3, :3] @ eye
        return m

    def projection(self, aspect: float, near: float, far: float) -> np.ndarray:
        """Camera -> clip (4, 4), OpenGL convention (z_ndc in [-1, 1])."""
        t = 1.0 / np.tan(np.radians(self.fov) / 2)
        m = np.zeros((4, 4))
        m[0, 0] = t / aspect
        m[1, 1] = t
        m[2, 2] = (far + near) / (near - far)
        m[2, 3] = 2 * far * near / (near - far)
        m[3, 2] = -1.0
        return m


def look_from(points: np.ndarray, direction, fov: float = 35.0, up_axis: int = 1) -> Camera:
    """A camera looking at a mesh's vertices (n, 3) (or its (2, 3) bounds) from `direction`
    (from their centre towards the eye), framing their bounding sphere."""
    pts = np.asarray(points, dtype=np.float64)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c = (lo + hi) / 2
    radius = max(float(np.linalg.norm(pts - c, axis=1).max()), 1e-12)
    dist = radius / np.sin(np.radians(fov) / 2) * 1.05
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    up = np.zeros(3)
    up[up_axis] = 1.0
    return Camera(eye=tuple(c + dist * d), target=tuple(c), up=tuple(up), fov=fov)


def orbit(points: np.ndarray, azimuth: float, elevation: float, fov: float = 35.0, up_axis: int = 1) -> Camera:
    """A camera around a mesh's vertices (n, 3) (or its (2, 3) bounds), at azimuth / elevation
    (degrees), framing their bounding sphere."""
    az, el = np.radians(azimuth), np.radians(elevation)
    # y-up: azimuth around +y, measured from +z toward +x
    a1, a2 = (up_axis + 2) % 3, (up_axis + 1) % 3
    d = np.zeros(3)
    d[a1] = np.cos(el) * np.cos(az)
    d[a2] = np.cos(el) * np.sin(az)
    d[up_axis] = np.sin(el)
    return look_from(points, d, fov, up_axis)
