"""Scenes for light maps whose answers are known or classic: a furnace, parallel plates, two
rooms sharing a thin wall, and the Cornell box. Each is a LightScene (flat-shaded quads, one
material per surface) and can be written as glTF for `bakery lightmap`.
"""

from __future__ import annotations

import numpy as np

from bakery.io.materials import Material
from bakery.lightmap.scene import LightScene
from bakery.mesh import Mesh


def _quad(a, b, c, d, n: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """A quad a b c d (counter-clockwise seen from its front) in n x n cells: (vertices, faces)."""
    a, b, c, d = (np.asarray(p, np.float64) for p in (a, b, c, d))
    s = np.linspace(0.0, 1.0, n + 1)
    S, T = np.meshgrid(s, s, indexing="ij")
    S, T = S.reshape(-1, 1), T.reshape(-1, 1)
    V = (1 - S) * (1 - T) * a + S * (1 - T) * b + S * T * c + (1 - S) * T * d
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    v00 = (i * (n + 1) + j).ravel()
    v10, v01, v11 = v00 + n + 1, v00 + 1, v00 + n + 2
    F = np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)])
    return V, F


def _box_quads(lo, hi, inward: bool):
    """The six faces of an axis-aligned box as quads facing out (or in)."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    quads = [
        ((x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)),  # +x
        ((x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)),  # -x
        ((x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)),  # +y
        ((x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)),  # -y
        ((x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)),  # +z
        ((x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0)),  # -z
    ]
    return [q[::-1] if inward else q for q in quads]


class _Builder:
    def __init__(self):
        self.V, self.F, self.mat, self.part = [], [], [], []
        self.materials: list[Material] = []
        self.parts: list[str] = []
        self._count = 0

    def material(self, m: Material) -> int:
        self.materials.append(m)
        return len(self.materials) - 1

    def add(self, quad, mat: int, part: str, n: int = 1) -> None:
        V, F = _quad(*quad, n=n)
        if part not in self.parts:
            self.parts.append(part)
        self.V.append(V)
        self.F.append(F + self._count)
        self._count += len(V)
        self.mat.append(np.full(len(F), mat))
        self.part.append(np.full(len(F), self.parts.index(part)))

    def scene(self, name: str, lights=()) -> LightScene:
        from bakery.mesh import face_normals

        V, F = np.concatenate(self.V), np.concatenate(self.F)
        fn, _ = face_normals(V, F)
        N = np.zeros_like(V)
        N[F.reshape(-1)] = np.repeat(fn, 3, axis=0)  # every quad has its own vertices: flat
        mesh = Mesh(vertices=V, faces=F, normals=N, name=name, material=np.concatenate(self.mat),
                    materials=tuple(self.materials), part=np.concatenate(self.part), part_names=tuple(self.parts))
        return LightScene(mesh=mesh, lights=list(lights), path=name)


def furnace(albedo: float = 0.5, radiance: float = 1.0, n: int = 4, size: float = 2.0) -> LightScene:
    """A closed box seen from inside, every face of albedo rho emitting radiance L: the
    irradiance everywhere inside is pi L / (1 - rho) (pi L with no bounce, pi L (1 + rho)
    with one)."""
    b = _Builder()
    m = b.material(Material(name="furnace", base_color=(albedo, albedo, albedo, 1.0),
                            emissive=(radiance, radiance, radiance)))
    h = size / 2
    for k, q in enumerate(_box_quads((-h, -h, -h), (h, h, h), inward=True)):
        b.add(q, m, f"wall{k}", n)
    return b.scene("furnace")


def parallel_plates(side: float = 1.0, gap: float = 0.5, radiance: float = 1.0, n: int = 1) -> LightScene:
    """A square emitter of radiance L over a black square receiver of the same size, gap
    apart; the receiver's irradiance is pi L F (plate_form_factor)."""
    b = _Builder()
    black = b.material(Material(name="receiver", base_color=(0.0, 0.0, 0.0, 1.0)))
    light = b.material(Material(name="emitter", base_color=(0.0, 0.0, 0.0, 1.0),
                                emissive=(radiance, radiance, radiance)))
    s = side
    b.add(((0, 0, 0), (s, 0, 0), (s, s, 0), (0, s, 0)), black, "receiver", n)
    b.add(((0, 0, gap), (0, s, gap), (s, s, gap), (s, 0, gap)), light, "emitter", n)
    return b.scene("plates")


def plate_form_factor(x: np.ndarray, y: np.ndarray, gap: float, side: float | tuple[float, float] = 1.0
                      ) -> np.ndarray:
    """The form factor from points (x, y, 0) (facing +z) to the square [0, side]^2 (or the
    rectangle [0, side[0]] x [0, side[1]]) at height gap facing down: the sum over the four
    rectangles the point's foot divides it into of the corner formula F = (A / sqrt(1 + A^2)
    atan(B / sqrt(1 + A^2)) + B / sqrt(1 + B^2) atan(A / sqrt(1 + B^2))) / (2 pi), A and B the
    rectangle's sides over the gap."""
    sx, sy = (side, side) if np.isscalar(side) else side
    total = np.zeros(np.broadcast(x, y).shape)
    for a in (x, sx - x):
        for b in (y, sy - y):
            sa = np.sign(a)
            sb = np.sign(b)
            A, B = np.abs(a) / gap, np.abs(b) / gap
            f = (A / np.sqrt(1 + A * A) * np.arctan(B / np.sqrt(1 + A * A))
                 + B / np.sqrt(1 + B * B) * np.arctan(A / np.sqrt(1 + B * B))) / (2 * np.pi)
            total = total + sa * sb * f
    return total


def two_rooms(wall: float = 0.02, size: float = 2.0, intensity: float = 10.0, n: int = 2) -> LightScene:
    """Two rooms side by side, as a level is modelled: one floor and one ceiling under and over
    both (x in [-size, size]), the outer walls, and between the rooms a wall `wall` thick (a
    closed thin box standing through the floor and the ceiling); single-sided surfaces facing
    the rooms; a point light in the first room (x < 0) only. A texel of the floor wider than
    the wall straddles it."""
    from bakery.lightmap.scene import Light

    b = _Builder()
    white = b.material(Material(name="white", base_color=(0.8, 0.8, 0.8, 1.0)))
    h = size / 2
    t = wall / 2
    L = size + t
    room = _box_quads((-L, -h, -h), (L, h, h), inward=True)  # +x -x +y -y +z -z
    for k, q in enumerate(room):
        b.add(q, white, ["east", "west", "ceiling", "floor", "north", "south"][k], 2 * n if k in (2, 3) else n)
    e = 1e-3 * size  # the wall passes through the floor and the ceiling
    for k, q in enumerate(_box_quads((-t, -h - e, -h - e), (t, h + e, h + e), inward=False)):
        if k in (0, 1):  # its faces towards the rooms; the others are inside floor, ceiling, walls
            b.add(q, white, "wall", n)
    light = Light(kind="point", position=(-size / 2 - t, 0.0, 0.0), direction=(0.0, 0.0, -1.0),
                  color=(1.0, 1.0, 1.0), intensity=intensity, name="lamp")
    return b.scene("two_rooms", lights=[light])


def cornell_box(n: int = 1) -> LightScene:
    """The Cornell box (after the Cornell program of computer graphics' measured scene): a
    1 x 1 x 1 room open at the front (+z), red left wall, green right wall, white floor, ceiling
    and back, two white blocks, and an emissive patch just under the ceiling, radiance
    (17, 12, 4) / 4 (warm, about 1/4 of the area of the original's lamp scaled up)."""
    b = _Builder()
    white = b.material(Material(name="white", base_color=(0.73, 0.73, 0.73, 1.0)))
    red = b.material(Material(name="red", base_color=(0.65, 0.05, 0.05, 1.0)))
    green = b.material(Material(name="green", base_color=(0.12, 0.45, 0.15, 1.0)))
    lamp = b.material(Material(name="lamp", base_color=(0.78, 0.78, 0.78, 1.0), emissive=(4.25, 3.0, 1.0)))
    room = _box_quads((0, 0, 0), (1, 1, 1), inward=True)
    b.add(room[0], green, "right", n)  # +x
    b.add(room[1], red, "left", n)  # -x
    b.add(room[2], white, "ceiling", n)  # +y
    b.add(room[3], white, "floor", n)  # -y
    b.add(room[5], white, "back", n)  # -z (the front, +z, is open)
    e = 0.999
    b.add(((0.37, e, 0.37), (0.63, e, 0.37), (0.63, e, 0.63), (0.37, e, 0.63)), lamp, "lamp", 1)
    for name, (cx, cz, w, hgt, ang) in {"short": (0.66, 0.62, 0.3, 0.3, -0.29),
                                        "tall": (0.33, 0.38, 0.3, 0.6, 0.29)}.items():
        c, s = np.cos(ang), np.sin(ang)
        for k, q in enumerate(_box_quads((-w / 2, 0, -w / 2), (w / 2, hgt, w / 2), inward=False)):
            if k == 3:  # the bottom stands on the floor, unseen
                continue
            q = [(cx + c * p[0] + s * p[2], p[1], cz - s * p[0] + c * p[2]) for p in q]
            b.add(q, white, f"{name}_block", n)
    return b.scene("cornell_box")


def write_scene(scene: LightScene, path: str) -> str:
    """Write a room as a GLB (its meshes, materials and lights: `bakery lightmap`'s input)."""
    from bakery.lightmap.files import save_scene_glb

    save_scene_glb(path, scene.mesh, scene.lights)
    return path
