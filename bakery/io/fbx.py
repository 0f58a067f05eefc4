"""FBX meshes, through Assimp (assimp-py, the extra ``bakery[fbx]``).

Assimp reads the geometry: the node tree and its transforms (pivots, pre- and post-rotations as
its helper nodes), polygons triangulated, every corner's own normal (hard edges and smoothing
groups stay split), every UV set, vertex colours, material names. It also turns the scene from the
file's axes (GlobalSettings' UpAxis, FrontAxis, CoordAxis) to +Y up, +Z front, +X right, glTF's
axes and OBJ's usual ones. It leaves the unit unapplied, which bakery reads itself from the
file's GlobalSettings (binary or ASCII): UnitScaleFactor, centimetres per file unit. bakery
converts to metres, the unit glTF and OBJ files from the same tools use, so an FBX in
centimetres bakes as the same meshes in metres do (the report says the scale applied and the
file's up axis).

Tangents stored in the file are not read: a bake computes MikkTSpace tangents itself. The names
of the UV sets (for ``--uv-set NAME``) come from the file's LayerElementUV records, in Assimp's
order.
"""

from __future__ import annotations

import os
import re
import struct
import zlib

import numpy as np

from bakery.errors import InputError

_MAGIC = b"Kaydara FBX Binary  \x00"
_ASSIMP_HELPER = "_$AssimpFbx$_"


# -- the file's own records: GlobalSettings and UV set names ------------------------------------

def _binary_nodes(data: bytes):
    """The binary FBX's node tree as (name, properties, children) triples, top level first."""
    version = struct.unpack_from("<I", data, 23)[0]
    wide = version >= 7500
    head = struct.Struct("<QQQ" if wide else "<III")
    null = head.size + 1

    def props(pos: int, n: int):
        out = []
        for _ in range(n):
            t = data[pos:pos + 1]
            pos += 1
            if t == b"Y":
                out.append(struct.unpack_from("<h", data, pos)[0])
                pos += 2
            elif t == b"C":
                out.append(bool(data[pos]))
                pos += 1
            elif t in (b"I", b"F"):
                out.append(struct.unpack_from("<i" if t == b"I" else "<f", data, pos)[0])
                pos += 4
            elif t in (b"D", b"L"):
                out.append(struct.unpack_from("<d" if t == b"D" else "<q", data, pos)[0])
                pos += 8
            elif t in (b"S", b"R"):
                ln = struct.unpack_from("<I", data, pos)[0]
                raw = data[pos + 4:pos + 4 + ln]
                out.append(raw.decode("utf-8", "replace") if t == b"S" else raw)
                pos += 4 + ln
            elif t in (b"f", b"d", b"l", b"i", b"b"):
                count, enc, ln = struct.unpack_from("<III", data, pos)
                pos += 12
                raw = data[pos:pos + ln]
                pos += ln
                out.append(("array", t.decode(), count, enc, raw))
            else:
                raise ValueError(f"unknown FBX property type {t!r}")
        return out

    def nodes(pos: int, end: int):
        out = []
        while pos < end:
            stop, n_props, plen = head.unpack_from(data, pos)
            if stop == 0:  # the null record that closes a list
                pos += null
                break
            name_len = data[pos + head.size]
            name = data[pos + head.size + 1:pos + head.size + 1 + name_len].decode("ascii", "replace")
            p = pos + head.size + 1 + name_len
            plist = props(p, n_props)
            children = nodes(p + plen, stop) if p + plen < stop else []
            out.append((name, plist, children))
            pos = stop
        return out

    return nodes(27, len(data))


def _array(value):
    kind, typ, count, enc, raw = value
    if enc == 1:
        raw = zlib.decompress(raw)
    return np.frombuffer(raw, {"f": "<f4", "d": "<f8", "l": "<i8", "i": "<i4", "b": "u1"}[typ], count)


def _p70(children) -> dict:
    """{name: value} of a Properties70 block's P records."""
    out = {}
    for name, props, _ in children:
        if name == "P" and len(props) >= 5:
            out[props[0]] = props[4]
    return out


def read_records(path: str) -> dict:
    """The file's GlobalSettings (unit, axes) and its geometries' UV set names:
    {"binary": bool, "version": int, "settings": {...}, "uv_sets": [[names of geometry 0], ...]}.
    InputError if the file is not an FBX."""
    with open(path, "rb") as fh:
        data = fh.read()
    if data.startswith(_MAGIC):
        try:
            tree = _binary_nodes(data)
        except (struct.error, ValueError, IndexError, zlib.error) as exc:
            raise InputError(f"{path}: a damaged binary FBX ({exc})") from None
        settings, uv_sets = {}, []
        for name, _, children in tree:
            if name == "GlobalSettings":
                for cname, _, grand in children:
                    if cname == "Properties70":
                        settings = _p70(grand)
            if name == "Objects":
                for cname, props, grand in children:
                    if cname == "Geometry" and len(props) >= 3 and props[2] == "Mesh":
                        uv_sets.append([next((str(pp[0]) for nn, pp, _ in layer if nn == "Name" and pp), "")
                                        for ln, _, layer in grand if ln == "LayerElementUV"])
        return {"binary": True, "version": struct.unpack_from("<I", data, 23)[0], "settings": settings,
                "uv_sets": uv_sets}
    head = data[:4096].decode("utf-8", "replace")
    if "FBXHeaderExtension" not in head and not re.search(r"^\s*;\s*FBX", head, re.M):
        raise InputError(f"{path}: not an FBX file (neither binary FBX nor ASCII FBX)")
    text = data.decode("utf-8", "replace")
    settings = {}
    gs = text.find("GlobalSettings:")
    if gs >= 0:
        for m in re.finditer(r'P:\s*"(\w+)",\s*"[^"]*",\s*"[^"]*",\s*"[^"]*",\s*([-0-9.eE+]+)',
                             text[gs:gs + 20000]):
            settings.setdefault(m.group(1), float(m.group(2)))
    uv_sets = []
    for geo in re.finditer(r'Geometry:\s*[^,]+,\s*"[^"]*",\s*"Mesh"\s*\{', text):
        nxt = text.find("Geometry:", geo.end())
        body = text[geo.end():nxt if nxt >= 0 else len(text)]
        uv_sets.append(re.findall(r'LayerElementUV:\s*\d+\s*\{\s*Version:\s*\d+\s*Name:\s*"([^"]*)"', body))
    version = re.search(r"FBXVersion:\s*(\d+)", text)
    return {"binary": False, "version": int(version.group(1)) if version else 0, "settings": settings,
            "uv_sets": uv_sets}


def unit_and_axes(settings: dict) -> tuple[float, dict]:
    """(metres per file unit, what the report says: the unit and the file's up axis, which
    Assimp turns to +Y)."""
    def get(key, default):
        v = settings.get(key, default)
        return int(v) if isinstance(v, (int, float)) and np.isfinite(v) else default

    up, up_s = get("UpAxis", 1), get("UpAxisSign", 1)
    unit = settings.get("UnitScaleFactor", 1.0)
    unit = float(unit) if isinstance(unit, (int, float)) and np.isfinite(unit) and unit > 0 else 1.0
    return unit / 100.0, {"unit_scale_factor_cm": unit, "scale_to_metres": unit / 100.0,
                          "up_axis": (("-" if up_s < 0 else "+") + "XYZ"[up]) if 0 <= up <= 2 else "?"}


# -- the meshes --------------------------------------------------------------------------------

def fbx_parts(path: str, *, uv_set=None, what: str = "mesh"):
    """(parts, info): the FBX's meshes as load_mesh's parts ((part dict, 4x4 world transform in
    metres, Y up), ...) and info for the report (unit, axes, UV sets)."""
    try:
        import assimp_py
    except ImportError:
        raise InputError(f"{what} {path}: reading FBX needs Assimp: pip install 'bakery[fbx]' (assimp-py)") from None
    records = read_records(path)
    scale, info = unit_and_axes(records["settings"])
    try:
        scene = assimp_py.import_file(path, assimp_py.Process_Triangulate | assimp_py.Process_SortByPType)
    except (RuntimeError, ValueError, MemoryError) as exc:
        if not records["uv_sets"]:  # Assimp refuses a scene without geometry
            raise InputError(f"{what} {path}: the FBX holds no meshes") from None
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{what} {path}: Assimp cannot read it ({first})") from None
    root = np.diag([scale, scale, scale, 1.0])
    for f in _texture_files(scene, path):
        if not os.path.isfile(f):
            raise InputError(f"{what} {path}: names texture {f}, which is not there")
    materials = [m.get("NAME", "") if isinstance(m, dict) else "" for m in (scene.materials or [])]
    meshes = list(scene.meshes or [])
    names_of_sets = records["uv_sets"]
    parts = []
    chosen_sets = set()

    def walk(node, parent, name):
        world = parent @ np.asarray(node.transformation, np.float64).reshape(4, 4)
        # a helper node of Assimp's (a pivot, a pre-rotation) is named after the node it belongs to
        label = (node.name or "").split(_ASSIMP_HELPER)[0] or name
        for k in node.mesh_indices or ():
            part = _part(meshes[k], k, label, materials, uv_set, names_of_sets, chosen_sets, path, what)
            if part is not None:
                parts.append((part, world))
        for child in node.children or ():
            walk(child, world, label)

    walk(scene.root_node, root, "")
    if not parts:
        raise InputError(f"{what} {path}: the FBX holds no triangle meshes")
    sets = sorted({n for names in names_of_sets for n in names if n})
    info.update({"uv_sets": sets, "uv_set": sorted(chosen_sets)[0] if len(chosen_sets) == 1 else
                 (sorted(chosen_sets) if chosen_sets else None)})
    return parts, info


def _part(mesh, index, name, materials, uv_set, names_of_sets, chosen, path, what):
    n_faces = int(mesh.num_faces)
    idx = np.asarray(mesh.indices, dtype=np.uint32).astype(np.int64)
    if n_faces == 0 or len(idx) != 3 * n_faces:
        return None  # points and lines (sorted into meshes of their own)
    v = np.asarray(mesh.vertices, dtype=np.float32).astype(np.float64).reshape(-1, 3)
    nrm = None if mesh.normals is None else np.asarray(mesh.normals, np.float32).astype(np.float64).reshape(-1, 3)
    sets = list(mesh.texcoords or [])
    widths = list(mesh.num_uv_components or [])
    # the set's names: the geometry's LayerElementUV names (Assimp keeps their order)
    names = names_of_sets[index] if index < len(names_of_sets) else []
    uv = None
    if sets:
        k = 0
        if uv_set is not None:
            if isinstance(uv_set, int) or (isinstance(uv_set, str) and uv_set.isdigit()):
                k = int(uv_set)
            elif uv_set in names:
                k = names.index(uv_set)
            else:
                raise InputError(f"{what} {path}: no UV set {uv_set!r} (it has "
                                 f"{', '.join(repr(n) for n in names) or str(len(sets)) + ' unnamed'})")
            if not 0 <= k < len(sets):
                raise InputError(f"{what} {path}: no UV set {uv_set!r} (it has {len(sets)}: 0..{len(sets) - 1})")
        w = widths[k] if k < len(widths) else 2
        raw = np.asarray(sets[k], np.float32).astype(np.float64)
        uv = raw.reshape(-1, 3)[:, :2] if raw.size == 3 * len(v) else raw.reshape(-1, max(w, 2))[:, :2]
        chosen.add(names[k] if k < len(names) and names[k] else str(k))
    elif uv_set is not None:
        raise InputError(f"{what} {path}: no UV set {uv_set!r} (the mesh has no UVs)")
    colors = None
    cols = getattr(mesh, "colors", None)
    if cols:
        c = np.asarray(cols[0], np.float32).astype(np.float64).reshape(len(v), -1)
        colors = np.clip(c[:, :3], 0.0, 1.0)
    k = int(mesh.material_index) if mesh.material_index is not None else -1
    material = materials[k] if 0 <= k < len(materials) else None
    if material == "DefaultMaterial":  # Assimp's stand-in where the file names none
        material = None
    v, faces, (nrm, uv, colors) = _weld(v, idx.reshape(-1, 3), (nrm, uv, colors))
    return {"vertices": v, "faces": faces, "normals": nrm, "uv": uv, "uv1": None, "tangents": None,
            "colors": colors, "name": name or getattr(mesh, "name", "") or "", "material_name": material}


def _weld(v, faces, attrs):
    """Assimp gives every corner its own vertex: the corners equal in position and every
    attribute become one vertex again (as the file's polygons share them)."""
    cols = [v] + [a for a in attrs if a is not None]
    key = np.ascontiguousarray(np.concatenate(cols, axis=1))
    _, first, inverse = np.unique(key.view(np.dtype((np.void, key.dtype.itemsize * key.shape[1]))).ravel(),
                                  return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")  # keep the file's order of first use
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    keep = first[order]
    return v[keep], rank[inverse.ravel()][faces], tuple(None if a is None else a[keep] for a in attrs)


def _texture_files(scene, path: str) -> list[str]:
    """The texture files the FBX's materials name (relative names resolved beside it; embedded
    textures, "*N", left out)."""
    folder = os.path.dirname(os.path.abspath(path))
    out = []
    for m in scene.materials or []:
        for files in (m.get("TEXTURES", {}) if isinstance(m, dict) else {}).values():
            for f in files if isinstance(files, (list, tuple)) else [files]:
                if isinstance(f, str) and f and not f.startswith("*"):
                    f = f.replace("\\", "/")
                    out.append(f if os.path.isabs(f) else os.path.join(folder, f))
    return out
