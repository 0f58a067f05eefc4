"""Numpy readers for the plain cases of binary PLY, OBJ and glTF 2.0.

`import trimesh` costs about 0.45 s here (it pulls in scipy.spatial and more), a third of a
1024^2 bake's whole budget, so the cases that need no scene graph are read directly:

- PLY, binary (either byte order): a ``vertex`` element of scalar properties (x, y, z; nx, ny,
  nz; texture_u/texture_v, u/v or s/t; red, green, blue (alpha) as uchar) and a ``face``
  element with one index list whose faces all have 3 corners (or all 4);
- OBJ: ``v`` (3 numbers), ``vt``, ``vn``, ``f`` lines with one index layout throughout
  (``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn``, positive indices), polygons fan-triangulated;
  ``o``, ``g``, ``s``, ``usemtl``, ``mtllib`` and comments are skipped;
- glTF / GLB with one buffer: the default scene's node hierarchy (matrix or TRS) over triangle
  primitives with float POSITION, NORMAL, TEXCOORD_0 and TANGENT (see :func:`read_gltf`).

Anything else returns None and the caller goes through trimesh, which reads everything. Both
readers give the geometry trimesh gives (tests check it corner by corner on every fixture);
vertices are split where UV or normal indices differ, as trimesh does. They work on whole
blocks of lines, never per byte in Python or in int64: a 1M-triangle OBJ (118 MB) reads in
4.5 s and 0.7 GB here, against trimesh's 6.1 s and 0.9 GB.
"""

from __future__ import annotations

import os
import warnings

import numpy as np

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2", "ushort": "u2",
    "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4",
    "double": "f8", "float64": "f8",
}
_PLY_UV = (("texture_u", "texture_v"), ("u", "v"), ("s", "t"))


def read_plain(path: str) -> dict | None:
    """{'vertices', 'faces', 'normals', 'uv', 'colors' (sRGB 0..1)} of a plain PLY or OBJ, or
    None when the file is not one of the plain cases. An OBJ with `o` or `g` statements also
    gives 'part' (F,) int, an index into 'part_names' (list of str, "" for faces above the first),
    and one with `usemtl` statements 'material' and 'material_names' likewise.
    """
    suffix = os.path.splitext(path)[1].lower()
    with open(path, "rb") as fh:
        data = fh.read()
    if suffix == ".ply":
        return _read_ply(data)
    if suffix == ".obj":
        return _read_obj(data)
    return None


def _read_ply(data: bytes) -> dict | None:
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        return None
    nl = data.find(b"\n", end)
    if nl < 0:
        return None
    fmt = None
    elements: list[tuple[str, int, list]] = []
    for line in data[:end].decode("ascii", "replace").splitlines()[1:]:
        parts = line.split()
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        if parts[0] == "format" and len(parts) >= 2:
            fmt = parts[1]
        elif parts[0] == "element" and len(parts) == 3 and parts[2].isdigit():
            elements.append((parts[1], int(parts[2]), []))
        elif parts[0] == "property" and elements:
            if parts[1] == "list" and len(parts) == 5 and parts[2] in _PLY_TYPES and parts[3] in _PLY_TYPES:
                elements[-1][2].append((parts[4], (_PLY_TYPES[parts[2]], _PLY_TYPES[parts[3]])))
            elif len(parts) == 3 and parts[1] in _PLY_TYPES:
                elements[-1][2].append((parts[2], _PLY_TYPES[parts[1]]))
            else:
                return None
        else:
            return None
    order = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(fmt)
    if order is None or [e[0] for e in elements[:2]] != ["vertex", "face"]:
        return None
    body = memoryview(data)[nl + 1:]
    pos = 0
    vertex = faces = None
    for name, count, props in elements:
        if all(isinstance(t, str) for _, t in props):
            dtype = np.dtype([(p, order + t) for p, t in props])
            if len(body) < pos + dtype.itemsize * count:
                return None  # truncated: trimesh reports it
            rec = np.frombuffer(body, dtype, count, pos)
            pos += dtype.itemsize * count
            if name == "vertex":
                vertex = rec
            continue
        if name != "face" or len(props) != 1 or props[0][0] not in ("vertex_indices", "vertex_index") or count == 0:
            return None
        count_t, index_t = props[0][1]
        if len(body) < pos + np.dtype(count_t).itemsize:
            return None
        corners = int(np.frombuffer(body, order + count_t, 1, pos)[0])
        if corners not in (3, 4):
            return None
        dtype = np.dtype([("n", order + count_t), ("i", order + index_t, (corners,))])
        if len(body) < pos + dtype.itemsize * count:
            return None
        rec = np.frombuffer(body, dtype, count, pos)
        if not (rec["n"] == corners).all():
            return None  # mixed polygons: trimesh triangulates them
        pos += dtype.itemsize * count
        faces = _fan_ragged(rec["i"].astype(np.int64).reshape(-1), np.full(count, corners))
    names = vertex.dtype.names if vertex is not None else ()
    if faces is None or not {"x", "y", "z"} <= set(names):
        return None
    out = {"vertices": _columns(vertex, "xyz"), "faces": faces, "normals": None, "uv": None, "colors": None}
    if {"nx", "ny", "nz"} <= set(names):
        out["normals"] = _columns(vertex, ("nx", "ny", "nz"))
    for u, v in _PLY_UV:
        if u in names and v in names:
            out["uv"] = _columns(vertex, (u, v))
            break
    if {"red", "green", "blue"} <= set(names):
        if any(vertex.dtype[c] != np.uint8 for c in ("red", "green", "blue")):
            return None
        out["colors"] = _columns(vertex, ("red", "green", "blue")) / 255.0
    return out


def _columns(rec: np.ndarray, names) -> np.ndarray:
    return np.stack([rec[c].astype(np.float64) for c in names], axis=1)


_OBJ_SKIP = (b"o", b"g", b"s", b"usemtl", b"mtllib")
_OBJ_LAYOUTS = {(0, False): 1, (1, False): 2, (2, True): 2, (2, False): 3}  # (slashes, "//") -> numbers


def _read_obj(data: bytes) -> dict | None:
    if b"\r" in data:
        data = data.replace(b"\r", b"")
    if not data.endswith(b"\n"):
        data += b"\n"
    buf = np.frombuffer(data, np.uint8)
    ends = np.flatnonzero(buf == 10)
    starts = np.concatenate([[0], ends[:-1] + 1])
    at = lambda k: buf[np.minimum(starts + k, buf.size - 1)]  # noqa: E731 (k-th byte of each line)
    c0, c1, c2 = at(0), at(1), at(2)
    blank1, blank2 = (c1 == 32) | (c1 == 9), (c2 == 32) | (c2 == 9)
    kinds = {
        b"v": (c0 == ord("v")) & blank1, b"vt": (c0 == ord("v")) & (c1 == ord("t")) & blank2,
        b"vn": (c0 == ord("v")) & (c1 == ord("n")) & blank2, b"f": (c0 == ord("f")) & blank1,
    }
    known = kinds[b"v"] | kinds[b"vt"] | kinds[b"vn"] | kinds[b"f"]
    # (line, name) of the object, group and material statements
    groups: dict[bytes, list] = {b"o": [], b"g": [], b"usemtl": []}
    for i in np.flatnonzero(~known & (ends > starts)):
        # comments, smoothing groups and materials are skipped; any other statement goes to trimesh
        words = data[starts[i]:ends[i]].split(None, 1)
        if words and not (words[0].startswith(b"#") or words[0] in _OBJ_SKIP):
            return None
        if words and words[0] in groups:
            groups[words[0]].append((int(i), words[1].strip().decode("utf-8", "replace") if len(words) > 1 else ""))
    if not kinds[b"f"].any():
        return None
    text = {}
    for key, mask in kinds.items():
        text[key] = _lines(data, starts, ends, mask, key) if mask.any() else None
    v = _numbers(text[b"v"], 3)  # "v x y z r g b" (vertex colours) goes to trimesh
    vt = _numbers(text[b"vt"], None) if text[b"vt"] is not None else None
    vn = _numbers(text[b"vn"], 3) if text[b"vn"] is not None else None
    if v is None or (text[b"vt"] is not None and vt is None) or (text[b"vn"] is not None and vn is None):
        return None
    parsed = _faces(text[b"f"])
    if parsed is None:
        return None
    idx, layout, corners = parsed  # idx: (corners, k) one-based
    vi = idx[:, 0] - 1
    ti = idx[:, 1] - 1 if layout in ("v/vt", "v/vt/vn") else None
    ni = idx[:, -1] - 1 if layout in ("v//vn", "v/vt/vn") else None
    for ind, table in ((vi, v), (ti, vt), (ni, vn)):
        if ind is not None and (table is None or ind.min() < 0 or ind.max() >= len(table)):
            return None  # relative (negative) or out-of-range indices: trimesh's rules apply
    # one vertex per distinct (v, vt, vn) triple, as trimesh splits them
    parts = [(a, len(t)) for a, t in ((vi, v), (ti, vt), (ni, vn)) if a is not None]
    key = np.zeros(len(vi), np.int64)
    span = 1
    for a, size in reversed(parts):  # one integer per triple (mixed radix), when it fits in int64
        key += a * span
        span *= size
    if span >= 2 ** 62:
        return None
    uniq, inverse = np.unique(key, return_inverse=True)
    out = {"normals": None, "uv": None, "colors": None}
    digits = []
    rest = uniq
    for a, size in reversed(parts):
        digits.append(rest % size)
        rest = rest // size
    digits = digits[::-1]  # per part, in the order of `parts`
    out["vertices"] = v[digits[0]]
    if ti is not None:
        out["uv"] = vt[digits[1], :2]
    if ni is not None:
        out["normals"] = vn[digits[-1]]
    out["faces"] = _fan_ragged(inverse.reshape(-1), corners)
    # parts: the `o` objects, or the `g` groups of a file without objects; each face belongs to
    # the statement above it (faces above the first belong to an unnamed part "")
    named = groups[b"o"] or groups[b"g"]
    face_line = np.flatnonzero(kinds[b"f"]) if named or groups[b"usemtl"] else None
    if named:
        names = [""] + [name for _, name in named]
        of_line = np.searchsorted(np.array([ln for ln, _ in named]), face_line)  # 0: above the first
        out["part"], out["part_names"] = np.repeat(of_line, corners - 2), names
    if groups[b"usemtl"]:  # each face's material: the usemtl statement above it ("" above the first)
        used = groups[b"usemtl"]
        of_line = np.searchsorted(np.array([ln for ln, _ in used]), face_line)
        out["material"], out["material_names"] = np.repeat(of_line, corners - 2), [""] + [n for _, n in used]
    return out


def _fan_ragged(corner_vertex: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Polygons of `corners[i]` consecutive entries of corner_vertex -> fan triangles (0, j, j + 1)."""
    if (corners == 3).all():
        return corner_vertex.reshape(-1, 3).astype(np.int64, copy=False)
    first = np.cumsum(corners) - corners
    ntri = corners - 2
    poly = np.repeat(np.arange(len(corners)), ntri)
    j = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri) + 1
    base = first[poly]
    return corner_vertex[np.stack([base, base + j, base + j + 1], axis=1)].astype(np.int64)


def _lines(data: bytes, starts: np.ndarray, ends: np.ndarray, mask: np.ndarray, keyword: bytes) -> bytes:
    """The selected lines, newline-terminated, with their keyword blanked out. Consecutive
    selected lines (an OBJ's v, vt, vn and f lines mostly come in blocks) are sliced together."""
    idx = np.flatnonzero(mask)
    cut = np.flatnonzero(np.diff(idx) != 1) + 1
    first = idx[np.concatenate([[0], cut])]
    last = idx[np.concatenate([cut - 1, [len(idx) - 1]])]
    if len(first) > 100_000:
        return b""  # lines of all kinds interleaved: not a plain file (trimesh reads it)
    block = b"".join(data[s:e + 1] for s, e in zip(starts[first].tolist(), ends[last].tolist()))
    # in a block of one kind, the keyword's letters occur nowhere but at line starts
    return block.translate(None, keyword) if keyword != b"f" else block.replace(b"f", b" ")


def _tokens(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions of the token starts and of the newlines of a text (uint8 array)."""
    gap = (t == 32) | (t == 9) | (t == 10)
    start = ~gap
    start[1:] &= gap[:-1]
    return np.flatnonzero(start), np.flatnonzero(t == 10)


def _parse(text: bytes, expected: int, dtype=np.float64) -> np.ndarray | None:
    """The whitespace-separated numbers of `text`, when there are exactly `expected` of them
    (as integers with dtype int64: a token that is not one stops the parse short, so None)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            values = np.fromstring(text.decode("ascii"), dtype=dtype, sep=" ")
        except (ValueError, UnicodeDecodeError):
            return None
    return values if values.size == expected else None


def _numbers(text: bytes | None, per_line: int | None) -> np.ndarray | None:
    """(lines, k) float64 numbers of newline-terminated lines, when every line holds the same
    count k (`per_line` when given); None otherwise."""
    if not text:
        return None
    tok, nl = _tokens(np.frombuffer(text, np.uint8))
    counts = np.bincount(np.searchsorted(nl, tok), minlength=len(nl))
    k = int(counts[0])
    if k == 0 or (counts != k).any() or (per_line is not None and k != per_line):
        return None
    values = _parse(text, k * len(nl))
    return None if values is None else values.reshape(-1, k)


def _faces(text: bytes | None):
    """Face lines -> ((corners, k) int64 one-based indices, layout, corners per face), or None
    unless every corner has the same layout and every face at least 3 corners."""
    if not text:
        return None
    t = np.frombuffer(text, np.uint8)
    tok, nl = _tokens(t)
    corners = np.bincount(np.searchsorted(nl, tok), minlength=len(nl))
    n = len(tok)
    if n == 0 or (corners < 3).any():
        return None
    slash = np.flatnonzero(t == ord("/"))
    per_token = np.bincount(np.searchsorted(tok, slash, side="right") - 1, minlength=n)
    pairs = slash[:-1][np.diff(slash) == 1]  # "//": an empty texture index
    doubles = np.bincount(np.searchsorted(tok, pairs, side="right") - 1, minlength=n)
    key = (int(per_token[0]), bool(doubles[0]))
    if key not in _OBJ_LAYOUTS or (per_token != key[0]).any() or (doubles != doubles[0]).any() or doubles[0] > 1:
        return None
    k = _OBJ_LAYOUTS[key]
    values = _parse(text.replace(b"/", b" "), n * k, np.int64)  # a non-integer index: None
    if values is None:
        return None
    layout = {(0, False): "v", (1, False): "v/vt", (2, True): "v//vn", (2, False): "v/vt/vn"}[key]
    return values.reshape(n, k), layout, corners


# -- glTF 2.0 -------------------------------------------------------------------------------

_GLTF_COMPONENTS = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_GLTF_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
# the attributes bakery reads, with the accessor type each must have (float components)
_GLTF_ATTRIBUTES = {"POSITION": "VEC3", "NORMAL": "VEC3", "TEXCOORD_0": "VEC2", "TEXCOORD_1": "VEC2", "TANGENT": "VEC4"}


def read_gltf(doc: dict, binary: bytes) -> list | None:
    """[(part, 4x4 transform)] for every mesh primitive instance of the default scene of a glTF
    document (JSON and its one binary buffer), or None unless the file is plain: one buffer,
    triangle primitives, float positions / normals / UVs / tangents, no vertex colours,
    compression, sparse accessors, morph targets, skins or required extensions.

    Parts hold vertices, faces, normals, uv (V flipped to the OBJ convention: origin at the
    bottom left), tangents (xyz, w) and colors (None), as trimesh's glTF loader gives them, and
    name: the node's name, or its mesh's where the node has none.
    """
    if doc.get("extensionsRequired") or len(doc.get("buffers", [])) != 1:
        return None
    if any("skin" in node for node in doc.get("nodes", [])):
        return None
    scenes = doc.get("scenes", [])
    if not scenes:
        return None
    scene = scenes[doc.get("scene", 0)]
    nodes = doc.get("nodes", [])
    meshes = doc.get("meshes", [])
    out = []
    stack = [(i, np.eye(4)) for i in scene.get("nodes", [])]
    seen = 0
    while stack:
        i, parent = stack.pop(0)
        seen += 1
        if seen > 100_000:
            return None  # a cycle or a pathological graph: trimesh's problem
        node = nodes[i]
        world = parent @ _node_matrix(node)
        if "mesh" in node:
            mesh = meshes[node["mesh"]]
            name = node.get("name") or mesh.get("name") or ""  # a part: the node, or its mesh when unnamed
            for prim in mesh.get("primitives", []):
                part = _primitive(doc, binary, prim)
                if part is None:
                    return None
                out.append((part | {"name": name, "gltf_material": prim.get("material")}, world))
        stack.extend((c, world) for c in node.get("children", []))
    return out


def _node_matrix(node: dict) -> np.ndarray:
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T  # column-major
    q = np.asarray(node.get("rotation", (0.0, 0.0, 0.0, 1.0)), dtype=np.float64)
    x, y, z, w = q / np.linalg.norm(q) if np.linalg.norm(q) > 0 else (0.0, 0.0, 0.0, 1.0)
    rot = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    m = np.eye(4)
    m[:3, :3] = rot * np.asarray(node.get("scale", (1.0, 1.0, 1.0)), dtype=np.float64)
    m[:3, 3] = node.get("translation", (0.0, 0.0, 0.0))
    return m


def _primitive(doc: dict, binary: bytes, prim: dict) -> dict | None:
    attrs = prim.get("attributes", {})
    if prim.get("mode", 4) != 4 or prim.get("targets") or prim.get("extensions") or "POSITION" not in attrs:
        return None
    if any(name.startswith("COLOR_") for name in attrs):
        return None  # vertex colours: trimesh converts them
    data = {}
    for name, kind in _GLTF_ATTRIBUTES.items():
        if name in attrs:
            data[name] = gltf_accessor(doc, binary, attrs[name], kind, float_only=True)
            if data[name] is None:
                return None
    v = data["POSITION"].astype(np.float64)
    if "indices" in prim:
        idx = gltf_accessor(doc, binary, prim["indices"], "SCALAR", float_only=False)
        if idx is None or idx.size % 3:
            return None
        faces = idx.astype(np.int64).reshape(-1, 3)
    else:
        if len(v) % 3:
            return None
        faces = np.arange(len(v), dtype=np.int64).reshape(-1, 3)
    uv = uv1 = None
    if "TEXCOORD_0" in data:
        uv = data["TEXCOORD_0"].astype(np.float64)
        uv[:, 1] = 1.0 - uv[:, 1]
    if "TEXCOORD_1" in data:
        uv1 = data["TEXCOORD_1"].astype(np.float64)
        uv1[:, 1] = 1.0 - uv1[:, 1]
    return {
        "vertices": v, "faces": faces,
        "normals": data["NORMAL"].astype(np.float64) if "NORMAL" in data else None,
        "uv": uv, "uv1": uv1, "tangents": data["TANGENT"].astype(np.float64) if "TANGENT" in data else None,
        "colors": None,
    }


def gltf_accessor(doc: dict, binary: bytes, index: int, kind: str, *, float_only: bool) -> np.ndarray | None:
    """An accessor's elements as (count, width) (or (count,) for SCALAR), read in place."""
    acc = doc["accessors"][index]
    ctype = _GLTF_COMPONENTS.get(acc.get("componentType"))
    if acc.get("type") != kind or ctype is None or "bufferView" not in acc or "sparse" in acc:
        return None
    if (ctype is np.float32) != float_only or acc.get("normalized"):
        return None
    view = doc["bufferViews"][acc["bufferView"]]
    width = _GLTF_WIDTH[kind]
    item = np.dtype(ctype).itemsize
    stride = view.get("byteStride") or item * width
    count = int(acc["count"])
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    need = stride * (count - 1) + item * width if count else 0
    if start + need > len(binary) or need > view["byteLength"] or stride % item:
        return None
    flat = np.frombuffer(binary, dtype=np.dtype(ctype).newbyteorder("<"), count=need // item, offset=start)
    out = np.lib.stride_tricks.as_strided(flat, shape=(count, width), strides=(stride, item))
    out = np.ascontiguousarray(out)
    return out[:, 0] if kind == "SCALAR" else out
