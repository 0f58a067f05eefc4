"""Built-in scenes with known answers: the demo's sample and the tests' analytic surfaces."""

from __future__ import annotations

import numpy as np

from bakery.mesh import Mesh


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
        from bakery.conventions import texel_centers_uv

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

    from bakery.mesh import save_obj, save_ply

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
    # pole vertices take the u of the middle of their wedge so pole triangles keep UV area: the
    # north pole triangle of wedge i uses pole vertex i, the south pole's vertex i + 1
    uv[: n_lon + 1, 0] += 0.5 / n_lon
    uv[-(n_lon + 1):, 0] -= 0.5 / n_lon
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

    from bakery.mesh import smooth_vertex_normals
    from bakery.scenes.procedural import fbm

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


class RoundedBox:
    """A box whose edges and corners are rounded: the points within `radius` of an inner box of
    half-extents `half - radius` (centred at the origin). Its normals and ray intersections are
    exact (the surface is a union of three slabs, twelve cylinders and eight spheres).

    half : (3,) half-extents of the whole box; radius : the rounding radius (< min(half)).
    """

    def __init__(self, half=(1.0, 1.0, 1.0), radius: float = 0.2):
        self.half = np.asarray(half, dtype=np.float64)
        self.radius = float(radius)
        self.inner = self.half - self.radius

    def normal(self, p: np.ndarray) -> np.ndarray:
        """(n, 3) unit outward normals at points p (n, 3) on (or near) the surface: the direction
        from the closest point of the inner box."""
        d = p - np.clip(p, -self.inner, self.inner)
        length = np.linalg.norm(d, axis=1, keepdims=True)
        return d / np.where(length > 0, length, 1.0)

    def intersect(self, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """(n,) distance t >= 0 along unit dirs (n, 3) to where each ray from outside (or on)
        the surface enters it; inf where it misses."""
        o, d = np.asarray(origins, np.float64), np.asarray(dirs, np.float64)
        r, b = self.radius, self.inner
        best = np.full(len(o), np.inf)
        for axis in range(3):  # the inner box grown by r along one axis
            grow = b.copy()
            grow[axis] += r
            best = np.minimum(best, _ray_box_entry(o, d, -grow, grow))
        for axis in range(3):  # cylinders along each edge of the inner box, clipped to its length
            a1, a2 = (axis + 1) % 3, (axis + 2) % 3
            for s1 in (-1.0, 1.0):
                for s2 in (-1.0, 1.0):
                    c = np.zeros(3)
                    c[a1], c[a2] = s1 * b[a1], s2 * b[a2]
                    t = _ray_circle_entry(o[:, [a1, a2]] - c[[a1, a2]], d[:, [a1, a2]], r)
                    along = o[:, axis] + t * d[:, axis]
                    best = np.minimum(best, np.where(np.abs(along) <= b[axis], t, np.inf))
        for corner in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3):
            best = np.minimum(best, _ray_circle_entry(o - corner * b, d, r))
        return best

    def mesh(self, n_flat: int = 48, n_bevel: int = 16) -> Mesh:
        """The surface as triangles with exact vertex normals: each face of the box a grid with
        `n_flat` cells across its flat part and `n_bevel` across each rounded band (evenly
        spaced in angle), 12 (n_flat + 2 n_bevel)^2 triangles in all, watertight."""
        r = self.radius
        verts, faces, offset = [], [], 0
        for axis in range(3):
            a1, a2 = (axis + 1) % 3, (axis + 2) % 3
            t1, t2 = (_bevel_coords(self.inner[a], r, n_flat, n_bevel) for a in (a1, a2))
            A, B = np.meshgrid(t1, t2, indexing="ij")
            n1, n2 = len(t1) - 1, len(t2) - 1
            i = (np.arange(n1)[:, None] * (n2 + 1) + np.arange(n2)[None, :]).ravel()
            quad = np.concatenate([np.stack([i, i + n2 + 1, i + n2 + 2], 1), np.stack([i, i + n2 + 2, i + 1], 1)])
            for side in (-1.0, 1.0):
                p = np.zeros(A.shape + (3,))
                p[..., axis] = side * self.half[axis]
                p[..., a1], p[..., a2] = A, B
                faces.append((quad if side > 0 else quad[:, ::-1]) + offset)
                verts.append(p.reshape(-1, 3))
                offset += A.size
        cube = np.concatenate(verts)
        # the box surface onto the rounded one: the inner box's closest point, then out by r
        q = np.clip(cube, -self.inner, self.inner)
        n = (cube - q) / np.linalg.norm(cube - q, axis=1, keepdims=True)
        v = q + r * n
        uniq, first, inv = np.unique(np.round(v, 12), axis=0, return_index=True, return_inverse=True)
        f = inv.reshape(-1)[np.concatenate(faces)].astype(np.int64)
        return Mesh(vertices=v[first], faces=f, normals=n[first], name="rounded-box")


def _bevel_coords(inner: float, r: float, n_flat: int, n_bevel: int) -> np.ndarray:
    """Grid coordinates along one axis of a box face: the flat part [-inner, inner] evenly, then
    each band out to inner + r at even angles of the rounding (x = inner + r tan(theta))."""
    flat = np.linspace(-inner, inner, n_flat + 1)
    band = inner + r * np.tan(np.linspace(0.0, np.pi / 4, n_bevel + 1)[1:])
    return np.concatenate([-band[::-1], flat, band])


def _ray_box_entry(o: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Entry distance t >= 0 of rays into an axis-aligned box (slab method); inf on a miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - o) / d, (hi - o) / d
    # a ray parallel to a slab is inside it for every t, or for none
    inside = (o >= lo) & (o <= hi)
    near = np.where(d != 0, np.minimum(t1, t2), np.where(inside, -np.inf, np.inf))
    far = np.where(d != 0, np.maximum(t1, t2), np.where(inside, np.inf, -np.inf))
    t_near, t_far = near.max(axis=1), far.min(axis=1)
    ok = (t_near <= t_far) & (t_far >= 0)
    return np.where(ok, np.maximum(t_near, 0.0), np.inf)


def _ray_circle_entry(o: np.ndarray, d: np.ndarray, r: float) -> np.ndarray:
    """Entry distance t >= 0 of rays (o, d: (n, k)) into the ball |x| <= r in k dimensions (a
    sphere for k = 3, an infinite cylinder's cross-section for k = 2); inf on a miss."""
    a = np.einsum("ij,ij->i", d, d)
    bh = np.einsum("ij,ij->i", o, d)
    c = np.einsum("ij,ij->i", o, o) - r * r
    disc = bh * bh - a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.sqrt(disc)
        t0 = (-bh - s) / a
        t1 = (-bh + s) / a
    ok = (disc >= 0) & (a > 0) & (t1 >= 0)
    return np.where(ok, np.maximum(t0, 0.0), np.inf)


def hard_cube(half=(1.0, 1.0, 1.0), margin: float = 4 / 1024) -> Mesh:
    """The low for a rounded box: a 12-triangle box with hard edges (each face its own normal)
    and one UV chart per face, the six charts in a 3 x 2 grid of squares (u across, rows from
    v = 0 up), each orientation-preserving seen from outside."""
    half = np.asarray(half, dtype=np.float64)
    cell = 1.0 / 3.0
    verts, norms, uvs, faces = [], [], [], []
    for f, (axis, side) in enumerate((a, s) for a in range(3) for s in (1.0, -1.0)):
        n = np.zeros(3)
        n[axis] = side
        u_dir, v_dir = np.zeros(3), np.zeros(3)
        u_dir[(axis + 1) % 3], v_dir[(axis + 2) % 3] = side, 1.0  # u x v = n
        corner = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
        p = n * half + corner[:, :1] * u_dir * half + corner[:, 1:] * v_dir * half
        col, row = f % 3, f // 3
        uv = np.stack([col * cell + margin + (corner[:, 0] + 1) / 2 * (cell - 2 * margin),
                       row * cell + margin + (corner[:, 1] + 1) / 2 * (cell - 2 * margin)], axis=1)
        verts.append(p)
        norms.append(np.tile(n, (4, 1)))
        uvs.append(uv)
        faces += [[4 * f, 4 * f + 1, 4 * f + 2], [4 * f, 4 * f + 2, 4 * f + 3]]
    return Mesh(vertices=np.concatenate(verts), faces=np.asarray(faces, dtype=np.int64),
                normals=np.concatenate(norms), uv=np.concatenate(uvs), name="hard-cube")


def _moved(mesh: Mesh, offset=(0.0, 0.0, 0.0), uv_scale=(1.0, 1.0), uv_offset=(0.0, 0.0)) -> Mesh:
    """A copy translated in space (and with its UVs scaled and moved)."""
    import dataclasses

    uv = None if mesh.uv is None else mesh.uv * np.asarray(uv_scale) + np.asarray(uv_offset)
    return dataclasses.replace(mesh, vertices=mesh.vertices + np.asarray(offset, dtype=np.float64), uv=uv)


def join_parts(parts: dict) -> Mesh:
    """One mesh of named parts {name: Mesh}, in order (attributes kept where every part has them)."""
    names = list(parts)
    meshes = list(parts.values())
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    cat = lambda key: (None if any(getattr(m, key) is None for m in meshes)  # noqa: E731
                       else np.concatenate([getattr(m, key) for m in meshes]))
    return Mesh(vertices=np.concatenate([m.vertices for m in meshes]),
                faces=np.concatenate([m.faces + o for m, o in zip(meshes, offsets)]),
                normals=cat("normals"), uv=cat("uv"),
                part=np.concatenate([np.full(m.n_faces, i, np.int64) for i, m in enumerate(meshes)]),
                part_names=tuple(names), name="+".join(names))


def two_parts(lift: float = 0.02, inset: float = 0.15) -> tuple[dict, dict]:
    """A part-matching scene: ({name: high part}, {name: low part}).

    A: a hard box low (2 x 2 x 1) over a rounded box high `inset` inside it, its top rippled.
    B: a thin plate hovering `lift` above A's top (low and high nearly coincide), so that rays
    from A's top searching outward meet B's high before A's own. Each low's charts have their
    own region of the map.
    """
    top = 0.5
    box = RoundedBox((1.0 - inset, 1.0 - inset, top - inset), 0.1).mesh(40, 8)
    v = box.vertices.copy()
    # ripples on A's top: z += a sin(4x) cos(3y), faded in over the upper bevel
    fade = np.clip((v[:, 2] - (top - inset - 0.15)) / 0.15, 0.0, 1.0)
    v[:, 2] += 0.03 * np.sin(4 * v[:, 0]) * np.cos(3 * v[:, 1]) * fade
    from bakery.mesh import smooth_vertex_normals

    a_high = Mesh(vertices=v, faces=box.faces, normals=smooth_vertex_normals(v, box.faces), name="A_high")
    z_b = top + lift + 0.04
    b_high = _moved(RoundedBox((0.38, 0.38, 0.03), 0.02).mesh(24, 4), (0, 0, z_b))
    a_low = _moved(hard_cube((1.0, 1.0, top)), uv_scale=(1.0, 0.75))
    b_low = _moved(hard_cube((0.4, 0.4, 0.04)), (0, 0, z_b), uv_scale=(0.45, 0.45), uv_offset=(0.0, 0.55))
    return {"A_high": a_high, "B_high": b_high}, {"A_low": a_low, "B_low": b_low}


def param_grid(point, normal, nu: int, nv: int, name: str = "grid") -> Mesh:
    """A surface given by point(s, t) and its unit normal(s, t) over (s, t) in [0, 1]^2 (arrays
    in, arrays (..., 3) out), as an nu x nv grid of quads (two triangles each) with UV = (s, t):
    the seams of a closed surface are duplicated columns, so every triangle's UVs lie in 0..1."""
    s, t = np.meshgrid(np.linspace(0.0, 1.0, nu + 1), np.linspace(0.0, 1.0, nv + 1), indexing="ij")
    v = point(s, t).reshape(-1, 3)
    n = normal(s, t).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = (i * (nv + 1) + j).ravel()
    b, c, d = a + nv + 1, a + nv + 2, a + 1
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]).astype(np.int64)
    uv = np.stack([s.ravel(), t.ravel()], axis=1)
    return Mesh(vertices=v, faces=faces, normals=n, uv=uv, name=name)


class Torus:
    """The torus of radii R (to the tube's centre) and r around the z axis. Its mean curvature
    at tube angle w (0 on the outer equator) is H = (R + 2 r cos w) / (2 r (R + r cos w)),
    positive outside, negative on the inner side when R < 2 r."""

    def __init__(self, R: float = 1.0, r: float = 0.6):
        self.R, self.r = float(R), float(r)

    def point(self, s, t):
        u, w = 2 * np.pi * s, 2 * np.pi * t
        rr = self.R + self.r * np.cos(w)
        return np.stack([rr * np.cos(u), rr * np.sin(u), self.r * np.sin(w)], axis=-1)

    def normal(self, s, t):
        u, w = 2 * np.pi * s, 2 * np.pi * t
        return np.stack([np.cos(w) * np.cos(u), np.cos(w) * np.sin(u), np.sin(w)], axis=-1)

    def mesh(self, nu: int, nv: int) -> Mesh:
        return param_grid(self.point, self.normal, nu, nv, name="torus")

    def mean_curvature_at(self, p: np.ndarray) -> np.ndarray:
        """H at points (n, 3) on (or near) the torus, from their tube angle."""
        w = np.arctan2(p[:, 2], np.hypot(p[:, 0], p[:, 1]) - self.R)
        return (self.R + 2 * self.r * np.cos(w)) / (2 * self.r * (self.R + self.r * np.cos(w)))


def tube(radius: float = 1.0, length: float = 2.0, nu: int = 64, nv: int = 4) -> Mesh:
    """An open cylinder of the radius around the z axis, z in [-length/2, length/2] (mean
    curvature 1 / (2 radius)), UV = (angle / 2 pi, (z + length/2) / length)."""
    def point(s, t):
        a = 2 * np.pi * s
        return np.stack([radius * np.cos(a), radius * np.sin(a), (t - 0.5) * length], axis=-1)

    def normal(s, t):
        a = 2 * np.pi * s
        return np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=-1)

    return param_grid(point, normal, nu, nv, name="tube")


def sphere(radius: float = 1.0, n: int = 128) -> Mesh:
    """A sphere of the radius as a cube sphere (6 n^2 quads), exact radial normals, no UVs."""
    d, f = cube_sphere(n)
    return Mesh(vertices=d * radius, faces=f, normals=d.copy(), name="sphere")


class Trench:
    """A floor between two long walls: the floor z = 0 for 0 <= y <= 1, walls y = 0 and y = 1 of
    height h, all 2 * half_length long in x. At distance y from the wall y = 0 the floor's
    cosine-weighted open fraction (its exact ambient occlusion, walls infinitely long) is
    ((1 - y) / sqrt((1 - y)^2 + h^2) + y / sqrt(y^2 + h^2)) / 2."""

    def __init__(self, h: float = 1.0, half_length: float = 100.0):
        self.h = float(h)
        self.half_length = float(half_length)

    def ao(self, y: np.ndarray) -> np.ndarray:
        y = np.asarray(y, dtype=np.float64)
        h = self.h
        return ((1 - y) / np.sqrt((1 - y) ** 2 + h * h) + y / np.sqrt(y * y + h * h)) / 2

    def high(self) -> Mesh:
        """Floor and walls, two triangles each, hard edges (each its own vertices and normal;
        the walls face into the trench)."""
        L, h = self.half_length, self.h
        quads = [  # corners counter-clockwise seen from the side the normal points to
            ([[-L, 0, 0], [L, 0, 0], [L, 1, 0], [-L, 1, 0]], [0, 0, 1]),  # floor
            ([[-L, 0, 0], [-L, 0, h], [L, 0, h], [L, 0, 0]], [0, 1, 0]),  # wall y = 0
            ([[-L, 1, 0], [L, 1, 0], [L, 1, h], [-L, 1, h]], [0, -1, 0]),  # wall y = 1
        ]
        v = np.array([c for q, _ in quads for c in q], dtype=np.float64)
        n = np.repeat(np.array([nn for _, nn in quads], dtype=np.float64), 4, axis=0)
        f = np.array([[4 * i, 4 * i + 1, 4 * i + 2] for i in range(3)] + [[4 * i, 4 * i + 2, 4 * i + 3] for i in range(3)],
                     dtype=np.int64)
        return Mesh(vertices=v, faces=f, normals=n, name="trench")

    def low(self, lift: float = 1e-3) -> Mesh:
        """The middle of the floor, x in [-0.5, 0.5], a hair above it, with UV = (x + 0.5, y)."""
        v = np.array([[-0.5, 0, lift], [0.5, 0, lift], [0.5, 1, lift], [-0.5, 1, lift]], dtype=np.float64)
        uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64)
        return Mesh(vertices=v, faces=np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0.0, 0, 1], (4, 1)), uv=uv,
                    name="trench-floor")


def shadow_wall(wall_x: float = 0.3, wall_h: float = 0.3) -> tuple[Mesh, Mesh]:
    """A light-map scene: (high, low). The high is the unit floor (z = 0, 0 <= x, y <= 1) and a
    thin wall standing on it at x = wall_x, wall_h high, running past the floor in y; the low is
    the floor a hair above it with UV = xy. A light at (0, y, zl) shadows the floor from the wall
    to x = wall_x zl / (zl - wall_h)."""
    floor = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    wall = [[wall_x, -1, 0], [wall_x, -1, wall_h], [wall_x, 2, wall_h], [wall_x, 2, 0]]
    v = np.array(floor + wall, dtype=np.float64)
    n = np.array([[0, 0, 1]] * 4 + [[-1, 0, 0]] * 4, dtype=np.float64)
    f = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]], dtype=np.int64)
    high = Mesh(vertices=v, faces=f, normals=n, name="shadow-wall")
    lv = np.array(floor, dtype=np.float64) + [0.0, 0.0, 1e-3]
    low = Mesh(vertices=lv, faces=np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0.0, 0, 1], (4, 1)),
               uv=lv[:, :2].copy(), name="floor")
    return high, low


class Slab:
    """A closed box of thickness t in z (the unit square in x, y): from the middle of its top face,
    rays into it around -z travel t / cos(theta) to the bottom (or out through a side)."""

    def __init__(self, t: float = 0.2):
        self.t = float(t)

    def high(self) -> Mesh:
        return hard_box((0.0, 0.0, -self.t), (1.0, 1.0, 0.0))

    def low(self) -> Mesh:
        v = np.array([[0.25, 0.25, 1e-3], [0.75, 0.25, 1e-3], [0.75, 0.75, 1e-3], [0.25, 0.75, 1e-3]])
        return Mesh(vertices=v, faces=np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0.0, 0, 1], (4, 1)),
                    uv=(v[:, :2] - 0.25) * 2, name="slab-top")


def hard_box(lo, hi) -> Mesh:
    """An axis-aligned box from corner lo to corner hi with hard edges (each face its own
    vertices and outward normal), 12 triangles."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    cube = hard_cube()
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    return Mesh(vertices=centre + cube.vertices * half, faces=cube.faces, normals=cube.normals, name="box")


class TradeScene:
    """The speed/accuracy trade scene: detail finer than a texel, with an exact answer.

    z = g(x) + h(y) on the unit square, g and h piecewise linear: a fine knurl (triangle waves of
    periods about 1/300, facets 1/600 wide: below a texel up to 512^2), a medium groove (periods
    about 1/25) and a broad swell (a sine through the breakpoints). Every cell of the grid of
    breakpoints is one plane, so the mesh *is* the surface (two triangles per cell, hard edges
    between cells), and the truth of any texel is exact: its footprint's unit normals averaged
    (area-weighted sums over the cells it overlaps, separable in x and y) and its heights
    averaged (antiderivatives of g and h). The low is the unit quad (UV = xy, frame = xyz).
    """

    # per axis: (fine period count, fine slope, medium period count, medium slope, swell amplitude, swell cycles, phase)
    axes = ((311.7, 0.6, 23.7, 0.35, 0.03, 1.3, 0.4), (287.3, 0.5, 31.1, 0.3, 0.025, 0.9, 1.7))

    def __init__(self):
        self.breaks, self.values = [], []
        for f1, s1, f2, s2, a, k, ph in self.axes:
            # triangle wave of slope +-s and period 1/f: creases every half period (offset: no
            # crease on a texel edge of power-of-two maps)
            creases = [(np.arange(int(2 * f) + 2) + 0.37) / (2 * f) for f in (f1, f2)]
            x = np.unique(np.concatenate([[0.0, 1.0], *[c[(c > 0) & (c < 1)] for c in creases]]))
            g = (self._tri(x, f1, s1) + self._tri(x, f2, s2) + a * np.sin(2 * np.pi * k * x + ph))
            self.breaks.append(x)
            self.values.append(g)

    @staticmethod
    def _tri(x, f, s):
        """Triangle wave of slope +-s, period 1/f, creases at (m + 0.37) / (2 f), zero mean."""
        t = x * 2 * f - 0.37  # crease at integers
        frac = t - np.floor(t)
        up = (np.floor(t).astype(np.int64) % 2) == 0
        return s / (2 * f) * np.where(up, frac, 1 - frac) - s / (4 * f)

    def high(self) -> Mesh:
        """Two triangles per cell, each cell its own four vertices with the cell's normal."""
        (x, gx), (y, hy) = zip(self.breaks, self.values)
        nx, ny = len(x) - 1, len(y) - 1
        slope_x = np.diff(gx) / np.diff(x)  # (nx,)
        slope_y = np.diff(hy) / np.diff(y)
        I, J = np.meshgrid(np.arange(nx), np.arange(ny))  # cell (column i, row j)
        I, J = I.ravel(), J.ravel()
        corner_i = np.stack([I, I + 1, I + 1, I], 1)
        corner_j = np.stack([J, J, J + 1, J + 1], 1)
        v = np.stack([x[corner_i], y[corner_j], gx[corner_i] + hy[corner_j]], axis=-1).reshape(-1, 3)
        n = np.stack([-slope_x[I], -slope_y[J], np.ones(len(I))], 1)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        base = 4 * np.arange(len(I))[:, None]
        faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
        return Mesh(vertices=v, faces=faces.astype(np.int64), normals=np.repeat(n, 4, axis=0), name="trade")

    def low(self) -> Mesh:
        return unit_quad()

    @staticmethod
    def _overlap(b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """(T, cells) length of each cell [b_k, b_k+1] inside each interval [lo_t, hi_t]."""
        return np.clip(np.minimum(hi[:, None], b[None, 1:]) - np.maximum(lo[:, None], b[None, :-1]), 0.0, None)

    @staticmethod
    def _mean_pl(b, val, lo, hi):
        """Mean of the piecewise-linear function (b, val) over each [lo, hi]: antiderivative
        differences (exact)."""
        seg = np.diff(b)
        cum = np.concatenate([[0.0], np.cumsum(seg * (val[:-1] + val[1:]) / 2)])
        slope = np.diff(val) / seg

        def F(t):
            k = np.clip(np.searchsorted(b, t, side="right") - 1, 0, len(seg) - 1)
            d = t - b[k]
            return cum[k] + val[k] * d + 0.5 * slope[k] * d * d
        return (F(hi) - F(lo)) / (hi - lo)

    def truth(self, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
        """(normals (H, W, 3) unit, the footprint mean of the unit normals renormalized;
        heights (H, W), the footprint mean) of an H x W map (row 0 at v = 1)."""
        (x, gx), (y, hy) = zip(self.breaks, self.values)
        sx, sy = np.diff(gx) / np.diff(x), np.diff(hy) / np.diff(y)
        u0, u1 = np.arange(width) / width, (np.arange(width) + 1) / width
        v1, v0 = 1 - np.arange(height) / height, 1 - (np.arange(height) + 1) / height
        Wx = self._overlap(x, u0, u1) * width  # (W, nx), rows sum to 1
        Wy = self._overlap(y, v0, v1) * height  # (H, ny)
        inv = 1.0 / np.sqrt(1.0 + sx[None, :] ** 2 + sy[:, None] ** 2)  # (ny, nx)
        comps = [-(inv * sx[None, :]), -(inv * sy[:, None]), inv]
        n = np.stack([Wy @ c @ Wx.T for c in comps], axis=-1)
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        hgt = self._mean_pl(y, hy, v0, v1)[:, None] + self._mean_pl(x, gx, u0, u1)[None, :]
        return n, hgt
