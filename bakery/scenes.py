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

    def texel_truth(self, height: int, width: int, mirror_left: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """The exact bake of this field onto unit_quad(mirror_left) at the texel centres:
        tangent-space normals (H, W, 3) and heights (H, W)."""
        from .conventions import texel_centers_uv

        u, v = texel_centers_uv(height, width)
        U, V = np.meshgrid(u, v)
        X = np.where(U < 0.5, 0.5 - U, U) if mirror_left else U
        n = self.normal(X, V)
        if mirror_left:
            # left half: T = -x (u grows with -x), sign -1, B = sign * cross(N, T) = +y
            n[..., 0] = np.where(U < 0.5, -n[..., 0], n[..., 0])
        return n, self.h(X, V)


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


def write_plane_scene(folder, n: int = 512) -> tuple[str, str]:
    """The height-field plane as files: folder/high.ply (heightfield_high(n)) and folder/low.obj
    (the unit quad). Returns their paths."""
    import os

    from .mesh import save_obj, save_ply

    high, low = os.path.join(folder, "high.ply"), os.path.join(folder, "low.obj")
    save_ply(high, heightfield_high(n))
    save_obj(low, unit_quad())
    return high, low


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


class BumpySphere:
    """A sphere displaced by a smooth analytic function: r(d) = 1 + a sin(3x + .5) sin(2y) cos(2.5z),
    for unit directions d = (x, y, z). Its surface is g(p) = |p| - r(p / |p|) = 0, so normals and
    ray intersections are known without any mesh."""

    def __init__(self, amplitude: float = 0.03):
        self.amplitude = amplitude

    def radius(self, d: np.ndarray) -> np.ndarray:
        """(n,) radius along unit directions d (n, 3)."""
        return 1.0 + self.amplitude * np.sin(3 * d[:, 0] + 0.5) * np.sin(2 * d[:, 1]) * np.cos(2.5 * d[:, 2])

    def implicit(self, p: np.ndarray) -> np.ndarray:
        """g(p): zero on the surface, growing outward."""
        length = np.linalg.norm(p, axis=1)
        return length - self.radius(p / length[:, None])

    def normal(self, p: np.ndarray, h: float = 1e-6) -> np.ndarray:
        """Unit outward normals (n, 3) at points on (or near) the surface: the gradient of g."""
        g = np.stack([(self.implicit(p + h * e) - self.implicit(p - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
        return g / np.linalg.norm(g, axis=1, keepdims=True)

    def intersect(self, origins: np.ndarray, dirs: np.ndarray, reach: float = 0.2, steps: int = 60) -> np.ndarray:
        """Signed distance t along unit dirs to the surface within [-reach, reach] (bisection)."""
        lo = np.full(len(origins), -reach)
        hi = np.full(len(origins), reach)
        for _ in range(steps):
            mid = (lo + hi) / 2
            out = self.implicit(origins + mid[:, None] * dirs) > 0
            hi, lo = np.where(out, mid, hi), np.where(out, lo, mid)
        return (lo + hi) / 2

    def mesh(self, directions: np.ndarray, faces: np.ndarray) -> Mesh:
        """The surface sampled at unit directions (V, 3) with the given triangles, exact normals."""
        v = directions * self.radius(directions)[:, None]
        return Mesh(vertices=v, faces=np.asarray(faces, dtype=np.int64), normals=self.normal(v), name="bumpy-sphere")


def cube_sphere(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A unit sphere from a cube with n x n quads per face pushed out radially: (unit directions
    (V, 3), faces (12 n^2, 3)); no poles, no slivers."""
    t = np.linspace(-1.0, 1.0, n + 1)
    A, B = np.meshgrid(t, t, indexing="ij")
    verts, faces = [], []
    i = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel()
    quad = np.concatenate([np.stack([i, i + n + 1, i + n + 2], 1), np.stack([i, i + n + 2, i + 1], 1)])
    offset = 0
    for axis in range(3):
        for side in (-1.0, 1.0):
            p = np.zeros((n + 1, n + 1, 3))
            p[..., axis] = side
            p[..., (axis + 1) % 3] = A
            p[..., (axis + 2) % 3] = B
            faces.append((quad if side > 0 else quad[:, ::-1]) + offset)
            verts.append(p.reshape(-1, 3))
            offset += (n + 1) * (n + 1)
    v = np.concatenate(verts)
    uniq, inv = np.unique(np.round(v, 12), axis=0, return_inverse=True)
    return uniq / np.linalg.norm(uniq, axis=1, keepdims=True), inv.reshape(-1)[np.concatenate(faces)].astype(np.int64)
