"""Write a baked low-poly for engines: glTF binary (.glb) with MikkTSpace TANGENT and the normal
map embedded, and OBJ + MTL with the same triangles, positions, normals and UVs.

glTF stores V flipped (origin top-left); that conversion happens here and nowhere else.
"""

from __future__ import annotations

import json
import os
import struct

import numpy as np

from bakery.mesh import Mesh, _atomic_write, save_obj, weld_positions


def split_for_tangents(mesh: Mesh, tangent: np.ndarray, sign: np.ndarray) -> tuple[Mesh, np.ndarray]:
    """Vertices split wherever corners of one vertex carry different frames.

    tangent : (F, 3, 3) per-corner unit tangents; sign : (F, 3) handedness.
    Returns the mesh (same triangles) and per-vertex tangents (V', 4) xyz + w.
    """
    F = mesh.n_faces
    corner_v = mesh.faces.reshape(-1)
    t4 = np.concatenate([tangent.reshape(-1, 3), sign.reshape(-1, 1)], axis=1).astype(np.float32)
    key = np.concatenate([corner_v[:, None].astype(np.float64), t4.astype(np.float64)], axis=1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    vmap = corner_v[first]
    out = Mesh(vertices=mesh.vertices[vmap], faces=inverse.reshape(F, 3).astype(np.int64),
               normals=mesh.normals[vmap], uv=mesh.uv[vmap], name=mesh.name, part=mesh.part, part_names=mesh.part_names)
    return out, t4[first].astype(np.float64)


def _pad4(b: bytes, fill: bytes = b"\x00") -> bytes:
    return b + fill * ((4 - len(b) % 4) % 4)


class GlbBuilder:
    """The binary chunk of a .glb as it is built: bufferViews and accessors over one buffer,
    each view 4-byte aligned; `write` adds them to the document and writes the file atomically."""

    FLOAT, UINT = 5126, 5125
    ARRAY, ELEMENT = 34962, 34963

    def __init__(self):
        self.blobs: list[bytes] = []
        self.views: list[dict] = []
        self.accessors: list[dict] = []
        self.size = 0

    def view(self, raw: bytes, target: int | None = None) -> int:
        """A bufferView of the bytes; its index."""
        v = {"buffer": 0, "byteOffset": self.size, "byteLength": len(raw)}
        if target is not None:
            v["target"] = target
        self.blobs.append(_pad4(raw))
        self.size += len(self.blobs[-1])
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, data: np.ndarray, comp: int, typ: str, target: int | None, minmax: bool = False) -> int:
        """An accessor of the array (its own bufferView); its index."""
        acc = {"bufferView": self.view(np.ascontiguousarray(data).tobytes(), target), "componentType": comp,
               "count": int(len(data)), "type": typ}
        if minmax:
            acc["min"] = [float(x) for x in data.min(axis=0)]
            acc["max"] = [float(x) for x in data.max(axis=0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def write(self, path: str, doc: dict) -> None:
        doc["accessors"] = self.accessors
        doc["bufferViews"] = self.views
        binary = b"".join(self.blobs)
        doc["buffers"] = [{"byteLength": len(binary)}]
        js = _pad4(json.dumps(doc, separators=(",", ":"), allow_nan=False).encode(), b" ")
        total = 12 + 8 + len(js) + 8 + len(binary)
        _atomic_write(path, [
            struct.pack("<III", 0x46546C67, 2, total),
            struct.pack("<II", len(js), 0x4E4F534A), js,
            struct.pack("<II", len(binary), 0x004E4942), binary,
        ])


def save_glb(path: str | os.PathLike, mesh: Mesh, tangents: np.ndarray | None, normal_png: bytes | None,
             color_png: bytes | None = None, extras: dict | None = None, *, textures: dict | None = None) -> None:
    """Write a .glb: POSITION, NORMAL, TEXCOORD_0 (V flipped), TANGENT (w = +-1), uint32
    indices, and a material whose normalTexture is the embedded PNG (OpenGL +Y, linear) and,
    when given, whose baseColorTexture is the embedded colour PNG (sRGB); textures adds PNGs by
    slot: "occlusion" (occlusionTexture: AO in R), "emissive" (emissiveTexture, sRGB, factor 1),
    "metallic_roughness" (roughness in G, metallic in B, factors 1). extras go into the asset's
    `extras` (glTF's place for application data: bakery's conventions)."""
    path = os.fspath(path)
    glb = GlbBuilder()
    add = glb.accessor
    FLOAT, UINT, ARRAY, ELEMENT = glb.FLOAT, glb.UINT, glb.ARRAY, glb.ELEMENT
    uv = mesh.uv.astype(np.float32).copy()
    uv[:, 1] = 1.0 - uv[:, 1]  # glTF: origin at the top-left
    attrs = {
        "POSITION": add(mesh.vertices.astype(np.float32), FLOAT, "VEC3", ARRAY, minmax=True),
        "NORMAL": add(mesh.normals.astype(np.float32), FLOAT, "VEC3", ARRAY),
        "TEXCOORD_0": add(uv, FLOAT, "VEC2", ARRAY),
    }
    if tangents is not None:
        attrs["TANGENT"] = add(tangents.astype(np.float32), FLOAT, "VEC4", ARRAY)
    indices = add(mesh.faces.astype(np.uint32).reshape(-1), UINT, "SCALAR", ELEMENT)
    material = {"name": "baked", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0],
                                                          "metallicFactor": 0.0, "roughnessFactor": 0.5}}
    doc = {
        "asset": {"version": "2.0", "generator": "bakery", **({"extras": extras} if extras else {})},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "low"}],
        "meshes": [{"name": "low", "primitives": [{"attributes": attrs, "indices": indices, "material": 0}]}],
        "materials": [material],
    }
    slots = [("normal", normal_png), ("color", color_png)] + list((textures or {}).items())
    for name, png in slots:
        if png is None:
            continue
        doc.setdefault("images", []).append({"bufferView": glb.view(png), "mimeType": "image/png", "name": name})
        doc["samplers"] = [{"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071}]
        doc.setdefault("textures", []).append({"source": len(doc["images"]) - 1, "sampler": 0})
        index = len(doc["textures"]) - 1
        pbr = material["pbrMetallicRoughness"]
        if name == "normal":
            material["normalTexture"] = {"index": index}
        elif name == "color":
            pbr["baseColorTexture"] = {"index": index}
            pbr["baseColorFactor"] = [1.0, 1.0, 1.0, 1.0]
        elif name == "occlusion":
            material["occlusionTexture"] = {"index": index}
        elif name == "emissive":
            material["emissiveTexture"] = {"index": index}
            material["emissiveFactor"] = [1.0, 1.0, 1.0]
        elif name == "metallic_roughness":
            pbr["metallicRoughnessTexture"] = {"index": index}
            pbr["metallicFactor"] = pbr["roughnessFactor"] = 1.0
        else:
            raise ValueError(name)
    glb.write(path, doc)


def save_obj_with_material(path: str | os.PathLike, mesh: Mesh, normal_map: str | None,
                           color_map: str | None = None, extra: dict | None = None) -> None:
    """OBJ (v / vt / vn) with an MTL naming the normal map and colour map (file names beside it);
    extra: more MTL map statements by keyword (map_Ke, map_Pr, map_Pm), None ones left out."""
    path = os.fspath(path)
    base = os.path.splitext(path)[0]
    mtl = base + ".mtl"
    lines = ["# written by bakery", "newmtl baked", "Kd 0.8 0.8 0.8", "Ks 0 0 0"]
    if normal_map:
        lines += [f"norm {normal_map}", f"map_Bump -bm 1 {normal_map}"]
    if color_map:
        lines += [f"map_Kd {color_map}"]
    lines += [f"{k} {v}" for k, v in (extra or {}).items() if v]
    _atomic_write(mtl, [("\n".join(lines) + "\n").encode()])
    save_obj(path, mesh, mtllib=os.path.basename(mtl), material="baked")


def save_cage(path: str | os.PathLike, low: Mesh, corners: np.ndarray) -> None:
    """Write a cage as OBJ (positions and faces): the low's triangles, in the low's order, with
    its corners at `corners` (F, 3, 3). Corners that share a position on the low and land on the
    same cage point share a vertex, so the cage is as connected as the rays are (split where
    they part) and can be edited as one surface; read back, it is a cage of the same low."""
    _, weld = weld_positions(low.vertices)
    flat = np.ascontiguousarray(corners.reshape(-1, 3), dtype=np.float64)
    # one vertex per (low position, cage position): distinct low vertices never merge
    key = np.concatenate([weld[low.faces].reshape(-1, 1).astype(np.float64), flat + 0.0], axis=1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    save_obj(path, Mesh(vertices=flat[first], faces=inverse.reshape(-1, 3).astype(np.int64), name="cage",
                        part=low.part, part_names=low.part_names))
