"""A scene to light-map: its meshes in world coordinates (every node's transform applied), their
materials (albedo, emission, double-sidedness), the light-map UVs they bring (glTF TEXCOORD_1),
and the scene's lights (glTF KHR_lights_punctual: point, spot, directional), read from glTF /
GLB or OBJ with MTL.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from bakery.errors import InputError
from bakery.mesh import Mesh, load_mesh


@dataclasses.dataclass(frozen=True)
class Light:
    """A punctual light in world coordinates. kind "point", "spot" or "directional"; position
    (3,) (point, spot); direction (3,) unit, the way the light shines (spot, directional);
    color (3,) linear; intensity: candela (point, spot: I cos / s^2 at a surface) or lux
    (directional: I cos); inner and outer cone angles in radians (spot); name."""

    kind: str
    position: tuple
    direction: tuple
    color: tuple
    intensity: float
    inner: float = 0.0
    outer: float = np.pi / 4
    name: str = ""


@dataclasses.dataclass
class LightScene:
    """mesh : the scene's triangles in world coordinates (parts: the nodes; materials per face);
    lights : [Light]; path : the file."""

    mesh: Mesh
    lights: list
    path: str

    @property
    def emissive_faces(self) -> np.ndarray:
        """(k,) the faces whose material emits."""
        m = self.mesh
        if m.material is None:
            return np.zeros(0, np.int64)
        emits = np.array([any(x > 0 for x in mat.emissive) for mat in m.materials] + [False])
        return np.flatnonzero(emits[m.material])

    def double_sided(self) -> np.ndarray:
        """(F,) bool: faces whose material is double-sided (both sides are surface)."""
        m = self.mesh
        if m.material is None:
            return np.zeros(m.n_faces, bool)
        ds = np.array([mat.double_sided for mat in m.materials] + [False])
        return ds[m.material]


def _node_worlds(doc: dict):
    """(node index, 4x4 world matrix) of every node of the default scene, parents first."""
    from bakery.io.readers import _node_matrix

    nodes = doc.get("nodes", [])
    scenes = doc.get("scenes", [])
    roots = scenes[doc.get("scene", 0)].get("nodes", []) if scenes else list(range(len(nodes)))
    stack = [(i, np.eye(4)) for i in roots]
    seen = 0
    while stack:
        i, parent = stack.pop(0)
        seen += 1
        if seen > 100_000:
            raise InputError("the glTF node tree has a cycle")
        if not isinstance(i, int) or not 0 <= i < len(nodes):
            raise InputError(f"the glTF scene names node {i!r}; the file has {len(nodes)}")
        world = parent @ _node_matrix(nodes[i])
        yield i, world
        stack.extend((c, world) for c in nodes[i].get("children", []))


def gltf_lights(doc: dict) -> list[Light]:
    """The KHR_lights_punctual lights of a glTF document, placed by their nodes."""
    defs = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    out = []
    if not defs:
        return out
    nodes = doc.get("nodes", [])
    for i, world in _node_worlds(doc):
        ref = nodes[i].get("extensions", {}).get("KHR_lights_punctual", {}).get("light")
        if ref is None:
            continue
        if not isinstance(ref, int) or not 0 <= ref < len(defs):
            raise InputError(f"node {i} names light {ref!r}; the file has {len(defs)}")
        d = defs[ref]
        kind = d.get("type")
        if kind not in ("point", "spot", "directional"):
            raise InputError(f"light {ref} is of type {kind!r}, not point, spot or directional")
        pos = world @ np.array([0.0, 0.0, 0.0, 1.0])
        direction = world[:3, :3] @ np.array([0.0, 0.0, -1.0])  # a light shines down its -Z
        n = np.linalg.norm(direction)
        direction = direction / n if n > 0 else np.array([0.0, 0.0, -1.0])
        spot = d.get("spot", {})
        values = {"color": d.get("color", (1.0, 1.0, 1.0)), "intensity": d.get("intensity", 1.0),
                  "innerConeAngle": spot.get("innerConeAngle", 0.0),
                  "outerConeAngle": spot.get("outerConeAngle", np.pi / 4)}
        for name, v in values.items():
            try:
                ok = bool(np.isfinite(np.asarray(v, np.float64)).all())
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise InputError(f"light {ref}'s {name} is {v!r}, not a finite number")
        out.append(Light(kind=kind, position=tuple(pos[:3] / pos[3]), direction=tuple(direction),
                         color=tuple(float(c) for c in values["color"]), intensity=float(values["intensity"]),
                         inner=float(values["innerConeAngle"]), outer=float(values["outerConeAngle"]),
                         name=d.get("name", "")))
    return out


def load_scene(path: str) -> LightScene:
    """The scene of a glTF / GLB or OBJ (+ MTL) file. InputError for what cannot be read."""
    mesh = load_mesh(path, what="scene", texture=False)
    lights = []
    if path.lower().endswith((".glb", ".gltf")):
        from bakery.mesh import _gltf_document

        try:
            doc, _ = _gltf_document(path)
            lights = gltf_lights(doc)
        except InputError as exc:
            raise InputError(f"scene {path}: {exc}") from None
        except Exception as exc:  # noqa: BLE001 - load_mesh read it; its lights are what is wrong
            raise InputError(f"scene {path}: its lights cannot be read ({type(exc).__name__})") from None
    for m in mesh.materials:  # a texture the scene names but lacks: before the slow part
        for slot in ("base_color", "emissive"):
            tex = m.textures.get(slot)
            if tex is not None and tex.blob is None and not os.path.isfile(tex.path):
                raise InputError(f"{path}: material {m.name or '(unnamed)'!r} names texture {tex.path}, which is "
                                 "not there")
    if mesh.normals is None:
        from bakery.bake.normals import angle_normals

        mesh = angle_normals(mesh)
    return LightScene(mesh=mesh, lights=lights, path=os.path.abspath(path))
