"""The high's materials: what a bake transfers from them (base colour, roughness, metallic,
emissive, the material's own normal map) and the names the ID map colours.

A :class:`Material` holds glTF's metallic-roughness model: factors, and textures by slot, read
from a glTF material (``pbrMetallicRoughness``, ``normalTexture``, ``emissiveTexture`` with
``KHR_materials_emissive_strength``) or an OBJ's MTL (``Kd``/``map_Kd``, ``Pr``/``map_Pr``,
``Pm``/``map_Pm``, ``Ke``/``map_Ke``, ``norm``/``map_Bump``). Textures are decoded the first time
a bake asks for them. Lookups are bilinear with repeat addressing at the hit's UV, in linear
light (sRGB textures are decoded).
"""

from __future__ import annotations

import dataclasses
import os
from typing import Optional

import numpy as np

from bakery.errors import InputError

# texture slots, and whether their texels are sRGB-encoded colour
SLOTS = {"base_color": True, "metallic_roughness": False, "roughness": False, "metallic": False, "emissive": True,
         "normal": False}


@dataclasses.dataclass
class Texture:
    """Where a texture's image is: a file, or bytes inside the mesh file (a GLB's buffer view,
    a data URI). `where` names it in messages."""

    where: str
    path: Optional[str] = None
    blob: Optional[bytes] = dataclasses.field(default=None, repr=False)
    _image: Optional[np.ndarray] = dataclasses.field(default=None, repr=False)

    def image(self) -> np.ndarray:
        """(H, W, C) float32 as stored (0..1), row 0 at the top; decoded once."""
        if self._image is None:
            from bakery.io.imageio import read_image

            if self.blob is not None:
                import tempfile

                suffix = ".png" if self.blob[:4] == b"\x89PNG" else ".jpg"
                with tempfile.NamedTemporaryFile(suffix=suffix) as tmp:
                    tmp.write(self.blob)
                    tmp.flush()
                    img, _ = read_image(tmp.name)
            else:
                if not os.path.isfile(self.path):
                    raise InputError(f"{self.where}: texture {self.path} not found")
                img, _ = read_image(self.path)
            self._image = np.ascontiguousarray(img, dtype=np.float32)
        return self._image


@dataclasses.dataclass
class Material:
    """One material of a mesh.

    name : as the file names it ("" when it has none)
    base_color : (4,) linear RGBA factor; metallic, roughness : factors 0..1
    emissive : (3,) linear factor, times the emissive strength; normal_scale : the normal
    map's x and y scale
    textures : slot (SLOTS) -> Texture
    """

    name: str
    base_color: tuple = (1.0, 1.0, 1.0, 1.0)
    metallic: float = 1.0
    roughness: float = 1.0
    emissive: tuple = (0.0, 0.0, 0.0)
    normal_scale: float = 1.0
    textures: dict = dataclasses.field(default_factory=dict)
    double_sided: bool = False  # glTF doubleSided: both sides are the surface (light maps)

    def has(self, channel: str) -> bool:
        """Whether the material gives this channel anything beyond glTF's defaults."""
        t = self.textures
        return {"color": "base_color" in t or tuple(self.base_color[:3]) != (1.0, 1.0, 1.0),
                "roughness": "metallic_roughness" in t or "roughness" in t or self.roughness != 1.0,
                "metallic": "metallic_roughness" in t or "metallic" in t or self.metallic != 1.0,
                "emissive": any(self.emissive),
                "normal": "normal" in t}[channel]

    def _lookup(self, slot: str, uv: np.ndarray) -> np.ndarray:
        from bakery.bake.sampling import sample_bilinear

        img = self.textures[slot].image()
        if SLOTS[slot]:
            from bakery.bake.mips import srgb_to_linear

            key = "_linear_" + slot
            cached = self.__dict__.get(key)
            if cached is None:
                cached = srgb_to_linear(img[:, :, :3]).astype(np.float32)
                self.__dict__[key] = cached
            img = cached
        return sample_bilinear(img, uv)

    def sample(self, channel: str, uv: np.ndarray) -> np.ndarray:
        """(n, k) values of a channel at UVs (n, 2): "color" linear RGB (k 3), "roughness",
        "metallic" (k 1), "emissive" linear RGB (k 3), "normal" tangent-space unit vectors (k 3,
        +Z where the material has no normal map)."""
        n = len(uv)
        t = self.textures
        if channel == "color":
            c = np.broadcast_to(np.asarray(self.base_color[:3], np.float64), (n, 3))
            return c * self._lookup("base_color", uv)[:, :3] if "base_color" in t else np.array(c)
        if channel in ("roughness", "metallic"):
            factor = self.roughness if channel == "roughness" else self.metallic
            if "metallic_roughness" in t:  # glTF: roughness in G, metallic in B
                px = self._lookup("metallic_roughness", uv)
                v = px[:, 1 if channel == "roughness" else 2] if px.shape[1] >= 3 else px[:, 0]
            elif channel in t:
                v = self._lookup(channel, uv)[:, 0]
            else:
                v = np.ones(n)
            return (factor * v)[:, None]
        if channel == "emissive":
            e = np.broadcast_to(np.asarray(self.emissive, np.float64), (n, 3))
            return e * self._lookup("emissive", uv)[:, :3] if "emissive" in t else np.array(e)
        if channel == "normal":
            if "normal" not in t:
                return np.tile([0.0, 0.0, 1.0], (n, 1))
            v = self._lookup("normal", uv)[:, :3] * 2.0 - 1.0
            v[:, :2] *= self.normal_scale
            length = np.linalg.norm(v, axis=1, keepdims=True)
            return np.where(length > 0, v / np.where(length > 0, length, 1.0), [0.0, 0.0, 1.0])
        raise ValueError(channel)


def _gltf_texture(doc: dict, binary: bytes, info: dict | None, folder: str, where: str) -> Texture | None:
    if not info or "index" not in info:
        return None
    try:
        src = doc["textures"][info["index"]].get("source")
        img = doc["images"][src]
    except (KeyError, IndexError, TypeError):
        raise InputError(f"{where}: a material names texture {info.get('index')!r}, which the file does not "
                         "have") from None
    if "bufferView" in img:
        view = doc["bufferViews"][img["bufferView"]]
        off = view.get("byteOffset", 0)
        return Texture(where, blob=bytes(binary[off:off + view["byteLength"]]))
    uri = img.get("uri", "")
    if uri.startswith("data:"):
        import base64

        return Texture(where, blob=base64.b64decode(uri.split(",", 1)[1]))
    if uri:
        from urllib.parse import unquote

        return Texture(where, path=os.path.join(folder, unquote(uri)))
    return None


def gltf_materials(doc: dict, binary: bytes, path: str) -> list[Material]:
    """The materials of a glTF document, in its order."""
    folder = os.path.dirname(os.path.abspath(path))
    out = []
    for i, m in enumerate(doc.get("materials", [])):
        pbr = m.get("pbrMetallicRoughness", {})
        tex = lambda info: _gltf_texture(doc, binary, info, folder, path)  # noqa: E731
        strength = m.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
        textures = {slot: t for slot, t in (("base_color", tex(pbr.get("baseColorTexture"))),
                                            ("metallic_roughness", tex(pbr.get("metallicRoughnessTexture"))),
                                            ("emissive", tex(m.get("emissiveTexture"))),
                                            ("normal", tex(m.get("normalTexture")))) if t is not None}
        out.append(Material(name=m.get("name") or f"material_{i}",
                            base_color=tuple(float(x) for x in pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0))),
                            metallic=float(pbr.get("metallicFactor", 1.0)),
                            roughness=float(pbr.get("roughnessFactor", 1.0)),
                            emissive=tuple(float(x) * float(strength) for x in m.get("emissiveFactor", (0, 0, 0))),
                            normal_scale=float(m.get("normalTexture", {}).get("scale", 1.0)),
                            textures=textures, double_sided=bool(m.get("doubleSided", False))))
    return out


def _numbers(words: list[str], n: int, default):
    try:
        vals = [float(w) for w in words[:n]]
    except ValueError:
        return default
    return tuple(vals) if len(vals) == n else default


def mtllibs(path: str) -> list[str]:
    """The MTL files an OBJ names (its mtllib lines), as written: a byte search finds the (rare)
    mtllib lines without splitting a large file into lines."""
    with open(path, "rb") as fh:
        data = fh.read()
    libs = []
    at = data.find(b"mtllib")
    while at >= 0:
        if at == 0 or data[at - 1:at] in (b"\n", b"\r"):
            end = data.find(b"\n", at)
            libs.append(data[at + 6:end if end >= 0 else None].strip().decode("utf-8", "replace"))
        at = data.find(b"mtllib", at + 6)
    return libs


def mtl_materials(path: str) -> dict[str, Material]:
    """name -> Material of the MTL files an OBJ names (mtllib), as far as they can be read."""
    folder = os.path.dirname(os.path.abspath(path))
    raw: dict[str, dict] = {}
    for lib in mtllibs(path):
        mtl = os.path.join(folder, lib)
        if not os.path.isfile(mtl):
            continue
        here = os.path.dirname(mtl)
        cur = None
        with open(mtl, encoding="utf-8", errors="replace") as fh:
            for ln in fh:
                words = ln.split()
                if not words or words[0].startswith("#"):
                    continue
                key, rest = words[0], words[1:]
                if key == "newmtl":
                    cur = raw.setdefault(" ".join(rest), {"textures": {}})
                elif cur is not None and rest:
                    slot = {"map_Kd": "base_color", "map_Pr": "roughness", "map_Pm": "metallic", "map_Ke": "emissive",
                            "norm": "normal", "map_Bump": "normal", "bump": "normal"}.get(key)
                    if slot is not None:
                        if slot == "normal" and "-bm" in rest[:-1]:
                            cur["bm"] = _numbers(rest[rest.index("-bm") + 1:], 1, (1.0,))[0]
                        cur["textures"].setdefault(slot, Texture(mtl, path=os.path.join(here, rest[-1])))
                    elif key in ("Kd", "Ke", "Pr", "Pm"):
                        cur[key] = _numbers(rest, 3 if key in ("Kd", "Ke") else 1, None)
    out = {}
    for name, r in raw.items():
        t = r["textures"]
        # a map replaces its factor (Kd under map_Kd, as OBJ importers read it); Ke scales map_Ke
        kd = (1.0, 1.0, 1.0) if "base_color" in t or r.get("Kd") is None else r["Kd"]
        ke = r.get("Ke") or ((1.0, 1.0, 1.0) if "emissive" in t else (0.0, 0.0, 0.0))
        rough = 1.0 if "roughness" in t or r.get("Pr") is None else r["Pr"][0]
        metal = (1.0 if "metallic" in t else 0.0) if r.get("Pm") is None or "metallic" in t else r["Pm"][0]
        out[name] = Material(name=name, base_color=tuple(kd) + (1.0,), metallic=metal, roughness=rough,
                             emissive=tuple(ke), normal_scale=r.get("bm", 1.0), textures=t)
    return out
