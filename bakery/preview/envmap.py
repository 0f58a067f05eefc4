"""Environment maps made from a scene (`bakery envmap`): the scene without the shiny object,
rendered by the preview's rasterizer from a point, camera at its centre, six 90-degree views,
one per cube face in OpenGL's order and layout (px nx py ny pz nz, the names `preview --env`
reads and shade.cube_lookup indexes by the reflection vector)."""

from __future__ import annotations

import dataclasses

import numpy as np

from bakery.errors import InputError
from bakery.mesh import Mesh
from bakery.preview.camera import Camera
from bakery.preview.cube import FACES as _FACES
from bakery.preview.render import RenderOptions, prepare, render

FACE_NAMES = ("px", "nx", "py", "ny", "pz", "nz")


def read_cube(folder: str, option: str = "--env") -> list[np.ndarray]:
    """The six faces of a cube map in `folder` (px nx py ny pz nz, any image format: float
    formats are linear radiance, integer ones sRGB), as linear RGB float32 in FACE_NAMES' order;
    `option` names the folder in the errors."""
    import os

    from bakery.io.imageio import read_radiance

    faces = []
    for n in FACE_NAMES:
        found = sorted(f for f in os.listdir(folder) if os.path.splitext(f)[0] == n) if os.path.isdir(folder) else []
        if not found:
            why = "is not a folder" if not os.path.isdir(folder) else f"has no {n} image"
            raise InputError(f"{option} {folder}: {why} (a cube map is six images named px nx py ny pz nz, "
                             "as bakery envmap writes them)")
        path = os.path.join(folder, found[0])
        face = read_radiance(path)
        bad = int((~np.isfinite(face) | (face < 0)).any(axis=2).sum())
        if bad:
            raise InputError(f"{option} {path}: {bad:,} pixels are not a radiance (NaN, infinite or negative)")
        faces.append(face)
    return faces


def _part_faces(mesh: Mesh, name: str) -> np.ndarray:
    """(F,) bool: the triangles of the part called `name` (case-insensitive)."""
    names = [n.lower() for n in mesh.part_names]
    if mesh.part is None or name.lower() not in names:
        have = ", ".join(repr(n) for n in mesh.part_names if n) or "none"
        raise InputError(f"{mesh.name}: no part named {name!r} to exclude (its parts: {have})")
    return np.isin(mesh.part, [i for i, n in enumerate(names) if n == name.lower()])


def face_cameras(at, near: float | None = None) -> list[tuple[Camera, bool]]:
    """For each cube face: a 90-degree camera at `at` whose image is the face (s right, t down),
    and whether the image must be mirrored (the right-handed camera against the face's s axis)."""
    at = np.asarray(at, dtype=np.float64)
    out = []
    for ax, sgn, (sa, ss), (ta, ts) in _FACES:
        f = np.zeros(3)
        f[ax] = sgn
        up = np.zeros(3)
        up[ta] = -ts  # t runs down the face image
        right = np.zeros(3)
        right[sa] = ss
        mirrored = float(np.dot(np.cross(f, up), right)) < 0
        out.append((Camera(eye=tuple(at), target=tuple(at + f), up=tuple(up), fov=90.0, near=near), mirrored))
    return out


def envmap(scene: Mesh, *, at=None, size: int = 128, exclude: str | None = None, lights: tuple | None = None,
           supersample: int = 1) -> tuple[list[np.ndarray], dict]:
    """The six faces (size x size x 3, sRGB) of the scene seen from `at` (default: the centre of
    the excluded part, else of the scene), without the part `exclude`. Unlit (colours as they
    are) unless lights are given: the shading must not follow each face's camera."""
    keep = np.ones(scene.n_faces, bool)
    centre_of = scene.faces
    if exclude is not None:
        ex = _part_faces(scene, exclude)
        centre_of = scene.faces[ex]
        keep = ~ex
    if not keep.any():
        raise InputError(f"{scene.name}: nothing left to render once {exclude!r} is excluded")
    if at is None:
        pts = scene.vertices[np.unique(centre_of)]
        at = (pts.min(axis=0) + pts.max(axis=0)) / 2
    part = None if scene.part is None else scene.part[keep]
    shown = dataclasses.replace(scene, faces=scene.faces[keep], part=part, tangents=None)
    prep = prepare(shown)
    opts = RenderOptions(width=size, height=size, supersample=supersample, lit=lights is not None, lights=lights,
                         cull_backfaces=False)
    # near plane: a small fraction of the scene's size (the eye is inside it)
    near = 1e-4 * float(np.linalg.norm(np.ptp(scene.vertices, axis=0)))
    faces = []
    for cam, mirrored in face_cameras(at, near=near):
        img = render(prep, cam, options=opts).image
        faces.append(np.ascontiguousarray(img[:, ::-1] if mirrored else img))
    return faces, {"at": [float(x) for x in at], "size": size, "excluded": exclude,
                   "triangles": int(keep.sum()), "lit": lights is not None}
