"""What a bake reads of the high at a hit beyond its shape: its mean curvature, its IDs
(materials, parts or vertex colours), its materials' channels at the hit's UV, and its own
normal maps. Made once per bake, only for the maps that need them (pipeline.py).
"""

from __future__ import annotations

import dataclasses
import hashlib
from typing import Optional

import numpy as np

from bakery.errors import InputError
from bakery.mesh import Mesh

_ID_SOURCES = ("material", "part", "vertex")


def name_color(name: str) -> tuple[int, int, int]:
    """A flat sRGB colour (0..255) that is a pure function of a name: the same material or part
    name is the same colour in every asset. Hue, saturation and value come from the name's
    SHA-256, kept vivid (saturation 0.55..1, value 0.7..1) so neighbours stay apart."""
    import colorsys

    d = hashlib.sha256(name.encode("utf-8")).digest()
    h = int.from_bytes(d[0:4], "little") / 2 ** 32
    s = 0.55 + 0.45 * d[4] / 255
    v = 0.70 + 0.30 * d[5] / 255
    return tuple(int(round(255 * c)) for c in colorsys.hsv_to_rgb(h, s, v))


@dataclasses.dataclass
class IdTable:
    """The labels of an ID bake: source ("material", "part", "vertex"), per-face labels
    (F,) or per-vertex labels (V,) (vertex colours), and the table, one entry per label:
    {"name", "color" [r, g, b] 0..255}."""

    source: str
    face: Optional[np.ndarray]
    vertex: Optional[np.ndarray]
    table: list

    def report(self) -> dict:
        return {"source": self.source, "table": self.table}


def id_table(high: Mesh, source: str = "auto") -> IdTable:
    """The high's ID labels from a source (auto: its materials, else its parts, else its
    vertex colours). InputError when it has none of the source asked for."""
    have = {"material": high.material is not None, "part": high.part is not None, "vertex": high.colors is not None}
    if source == "auto":
        source = next((s for s in _ID_SOURCES if have[s]), None)
        if source is None:
            raise InputError(f"{high.name}: --maps id needs materials (glTF materials, OBJ usemtl), named parts "
                             "(OBJ objects or groups, glTF nodes) or vertex colours, and the high has none")
    elif not have[source]:
        what = {"material": "materials (glTF materials, OBJ usemtl)", "part": "named parts (OBJ objects or groups, "
                "glTF nodes)", "vertex": "vertex colours"}[source]
        raise InputError(f"{high.name}: --id-source {source} needs {what}, and the high has none")
    if source == "vertex":
        from bakery.bake.mips import linear_to_srgb

        q = np.rint(linear_to_srgb(high.colors) * 255).astype(np.int64)
        uniq, label = np.unique(q, axis=0, return_inverse=True)
        table = [{"name": "#%02x%02x%02x" % tuple(c), "color": [int(x) for x in c]} for c in uniq]
        return IdTable(source, None, label.reshape(-1), table)
    labels = high.material if source == "material" else high.part
    names = [m.name for m in high.materials] if source == "material" else list(high.part_names)
    face = np.asarray(labels, np.int64).copy()
    if (face < 0).any():  # faces the file gives no material: one entry of their own
        names = names + ["(none)"]
        face[face < 0] = len(names) - 1
    table = [{"name": n or "(unnamed)", "color": list(name_color(n or "(unnamed)"))} for n in names]
    return IdTable(source, face, None, table)


@dataclasses.dataclass
class Surface:
    """The high's per-hit data for the maps that need it (any field None when no map does).

    curvature : (F,) mean curvature per triangle (curvature.py)
    ids : IdTable
    detail : the high's normal maps to apply to its normal: (tangent (F, 3, 3), sign (F, 3))
        MikkTSpace frames of the high, used where a face's material has a normal texture
    """

    high: Mesh
    curvature: Optional[np.ndarray] = None
    ids: Optional[IdTable] = None
    detail: Optional[tuple] = None

    def _uv(self, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
        uvt = self.high.uv[self.high.faces[face]]
        return np.einsum("nk,nkj->nj", bary, uvt)

    def material(self, channel: str, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """(n, k) a material channel ("color", "roughness", "metallic", "emissive", "normal") at
        hits on faces (n,) with barycentrics (n, 3), each face's own material (glTF's defaults
        where it has none)."""
        from bakery.io.materials import Material

        high = self.high
        n = len(face)
        width = 1 if channel in ("roughness", "metallic") else 3
        out = np.empty((n, width))
        mat = high.material[face] if high.material is not None else np.full(n, -1, np.int64)
        uv = self._uv(face, bary) if high.uv is not None else np.zeros((n, 2))
        for m in np.unique(mat).tolist():
            sel = mat == m
            material = high.materials[m] if m >= 0 else Material(name="")
            if high.uv is None and material.textures:
                material = dataclasses.replace(material, textures={})
            out[sel] = material.sample(channel, uv[sel])
        return out

    def mapped_normals(self, normals: np.ndarray, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """(3, m) the high's normals at hits (3, m, unit) perturbed by its materials' normal maps,
        decoded with the high's own MikkTSpace frames (n = normalize(x T + y B + z N), B = sign
        N x T, T interpolated), as a renderer shading the high would."""
        tangent, sign = self.detail
        t = np.einsum("nk,nkj->nj", bary, tangent[face]).T  # (3, m) interpolated, unnormalized
        w = np.where(np.einsum("nk,nk->n", bary, sign[face]) >= 0, 1.0, -1.0)
        b = w * np.cross(normals.T, t.T).T
        x = self.material("normal", face, bary).T  # (3, m) tangent space, +Z where no map
        v = x[0] * t + x[1] * b + x[2] * normals
        length = np.sqrt((v * v).sum(axis=0))
        return np.where(length > 0, v / np.where(length > 0, length, 1.0), normals)


def high_detail(high: Mesh):
    """The high's tangent frames (the file's TANGENT, else MikkTSpace), when some material of it
    has a normal texture and it has UVs (None otherwise): (tangent (F, 3, 3), sign (F, 3))."""
    if high.uv is None or high.material is None or not any("normal" in m.textures for m in high.materials):
        return None
    if high.tangents is not None:  # the file's own frames, as an engine shading it uses them
        t = high.tangents[high.faces]
        return np.ascontiguousarray(t[:, :, :3]), np.where(t[:, :, 3] >= 0, 1.0, -1.0)
    from bakery.bake.tangents import mesh_tangents

    frames = mesh_tangents(high)
    return frames.tangent, frames.sign
