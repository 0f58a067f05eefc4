"""Built-in scenes with known answers: the demo's sample and the tests' analytic surfaces."""

from __future__ import annotations

import numpy as np

from .mesh import Mesh


def grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A regular n x n cell grid on [0, 1]^2: (xy (V, 2) float64, faces (2 n^2, 3) int64)."""
    x = np.linspace(0.0, 1.0, n + 1)
    X, Y = np.meshgrid(x, x)
    xy = np.stack([X.ravel(), Y.ravel()], axis=1)
    i = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel()
    faces = np.concatenate([np.stack([i, i + 1, i + n + 2], 1), np.stack([i, i + n + 2, i + n + 1], 1)])
    return xy, faces.astype(np.int64)


class HeightField:
    """z = h(x, y) on the unit square: a few sines and Gaussian bumps, |h| <= 0.05.

    Methods give h and its exact gradient, so normals are known in closed form.
    """

    # (amplitude, kx, ky, phase) of sin(2 pi (kx x + ky y) + phase)
    waves = ((0.012, 1.0, 0.0, 0.3), (0.010, 0.0, 1.0, 1.1), (0.006, 1.0, 2.0, 0.0))
    # (amplitude, cx, cy, sigma) of a * exp(-r^2 / (2 s^2))
    bumps = ((0.015, 0.3, 0.65, 0.12), (-0.012, 0.7, 0.3, 0.1))

    def h(self, x, y):
        z = np.zeros_like(np.asarray(x, dtype=np.float64))
        for a, kx, ky, ph in self.waves:
            z = z + a * np.sin(2 * np.pi * (kx * x + ky * y) + ph)
        for a, cx, cy, s in self.bumps:
            z = z + a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * s * s))
        return z

    def grad(self, x, y):
        gx = np.zeros_like(np.asarray(x, dtype=np.float64))
        gy = np.zeros_like(gx)
        for a, kx, ky, ph in self.waves:
            c = a * 2 * np.pi * np.cos(2 * np.pi * (kx * x + ky * y) + ph)
            gx, gy = gx + c * kx, gy + c * ky
        for a, cx, cy, s in self.bumps:
            e = a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * s * s))
            gx, gy = gx - e * (x - cx) / (s * s), gy - e * (y - cy) / (s * s)
        return gx, gy

    def normal(self, x, y):
        """Exact unit normal (..., 3) = normalize(-h_x, -h_y, 1)."""
        gx, gy = self.grad(x, y)
        n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


def heightfield_high(n: int = 512, field: HeightField | None = None) -> Mesh:
    """The height field on an n x n grid (2 n^2 triangles) with exact vertex normals."""
    field = field or HeightField()
    xy, faces = grid(n)
    x, y = xy[:, 0], xy[:, 1]
    v = np.stack([x, y, field.h(x, y)], axis=1)
    return Mesh(vertices=v, faces=faces, normals=field.normal(x, y), name=f"heightfield{n}")


def unit_quad(mirror_left: bool = False) -> Mesh:
    """The low for the height field: the unit square at z = 0 with UV = xy and normal +Z.

    With mirror_left, the square is split at x = 0.5 into two charts and the left half's U is
    mirrored (u = 0.5 - x... so that it maps onto [0, 0.5] reversed), giving sign -1 there.
    """
    if not mirror_left:
        v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
        return Mesh(vertices=v, faces=np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0.0, 0, 1], (4, 1)),
                    uv=v[:, :2].copy(), name="quad")
    # left half x in [0, .5] -> u = 0.5 - x (mirrored), right half x in [.5, 1] -> u = x
    v = np.array([[0, 0, 0], [.5, 0, 0], [.5, 1, 0], [0, 1, 0],
                  [.5, 0, 0], [1, 0, 0], [1, 1, 0], [.5, 1, 0]], dtype=np.float64)
    uv = v[:, :2].copy()
    uv[:4, 0] = 0.5 - v[:4, 0]
    faces = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    return Mesh(vertices=v, faces=faces, normals=np.tile([0.0, 0, 1], (8, 1)), uv=uv, name="quad-mirrored")


def uv_sphere(n_lon: int = 48, n_lat: int = 24, radius: float = 1.0) -> Mesh:
    """A latitude-longitude sphere with UV u = longitude / 2 pi, v = 1 - colatitude / pi.

    The seam column is duplicated (u = 0 and u = 1) and pole triangles are single triangles
    (the degenerate half of each pole quad is dropped). Normals are the radial directions.
    """
    phi = np.linspace(0.0, 2 * np.pi, n_lon + 1)
    theta = np.linspace(0.0, np.pi, n_lat + 1)
    T, Pp = np.meshgrid(theta, phi, indexing="ij")  # (n_lat+1, n_lon+1)
    dirs = np.stack([np.sin(T) * np.cos(Pp), np.sin(T) * np.sin(Pp), np.cos(T)], axis=-1).reshape(-1, 3)
    uv = np.stack([Pp / (2 * np.pi), 1.0 - T / np.pi], axis=-1).reshape(-1, 2)
    # pole vertices take the u of the middle of their wedge so pole triangles keep UV area
    uv[: n_lon + 1, 0] += 0.5 / n_lon
    uv[-(n_lon + 1):, 0] += 0.5 / n_lon
    j, i = np.meshgrid(np.arange(n_lat), np.arange(n_lon), indexing="ij")
    a = (j * (n_lon + 1) + i).ravel()
    b, c, d = a + n_lon + 1, a + n_lon + 2, a + 1
    jj = j.ravel()
    tri1 = np.stack([a, b, c], 1)[jj < n_lat - 1]  # the lower triangle of each quad vanishes at the south pole
    tri2 = np.stack([a, c, d], 1)[jj > 0]  # the upper one at the north pole
    faces = np.concatenate([tri1, tri2]).astype(np.int64)
    return Mesh(vertices=dirs * radius, faces=faces, normals=dirs.copy(), uv=uv, name="uv-sphere")


def displaced_sphere(subdivisions: int = 6, amplitude: float = 0.06, frequency: float = 2.5, seed: int = 7) -> Mesh:
    """An icosphere displaced along its radius by fractal Perlin noise (the demo's high mesh)."""
    import trimesh

    from .mesh import smooth_vertex_normals
    from .procedural import fbm

    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    d = np.asarray(ico.vertices, dtype=np.float64)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = 1.0 + amplitude * fbm(d * frequency, octaves=4, seed=seed)
    v = d * r[:, None]
    f = np.asarray(ico.faces, dtype=np.int64)
    return Mesh(vertices=v, faces=f, normals=smooth_vertex_normals(v, f), name="displaced-sphere")
