"""Numpy readers for the plain cases of the two simplest mesh formats: binary PLY and OBJ.

`import trimesh` costs about 0.45 s here (it pulls in scipy.spatial and more), a third of a
1024^2 bake's whole budget, so the cases that need no scene graph are read directly:

- PLY, binary (either byte order): a ``vertex`` element of scalar properties (x, y, z; nx, ny,
  nz; texture_u/texture_v, u/v or s/t; red, green, blue (alpha) as uchar) and a ``face``
  element with one index list whose faces all have 3 corners (or all 4);
- OBJ: ``v`` (3 numbers), ``vt``, ``vn``, ``f`` lines with one index layout throughout
  (``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn``, positive indices), polygons fan-triangulated;
  ``o``, ``g``, ``s``, ``usemtl``, ``mtllib`` and comments are skipped.

Anything else returns None and the caller goes through trimesh, which reads everything. Both
readers give the geometry trimesh gives (tests check it corner by corner on every fixture);
vertices are split where UV or normal indices differ, as trimesh does.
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
    None when the file is not one of the plain cases."""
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
        faces = _fan(rec["i"].astype(np.int64))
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


def _fan(poly: np.ndarray) -> np.ndarray:
    """(F, k) polygons -> (F * (k - 2), 3) triangles (0, i, i + 1), polygon by polygon."""
    k = poly.shape[1]
    if k == 3:
        return np.ascontiguousarray(poly)
    i = np.arange(1, k - 1)
    return np.stack([np.repeat(poly[:, :1], k - 2, axis=1), poly[:, i], poly[:, i + 1]], axis=2).reshape(-1, 3)


_OBJ_SKIP = (b"o", b"g", b"s", b"usemtl", b"mtllib")
_OBJ_LAYOUTS = {(0, False): 1, (1, False): 2, (2, True): 2, (2, False): 3}  # (slashes, "//") -> numbers


def _read_obj(data: bytes) -> dict | None:
    if b"\r" in data:
        data = data.replace(b"\r", b"")
    buf = np.frombuffer(data + b"\n", np.uint8)
    ends = np.flatnonzero(buf == 10)
    starts = np.concatenate([[0], ends[:-1] + 1])
    c0 = buf[starts]
    c1 = buf[np.minimum(starts + 1, buf.size - 1)]
    blank = (c1 == 32) | (c1 == 9)
    is_v, is_f = (c0 == ord("v")) & blank, (c0 == ord("f")) & blank
    is_vt = (c0 == ord("v")) & (c1 == ord("t")) & (buf[np.minimum(starts + 2, buf.size - 1)] == 32)
    is_vn = (c0 == ord("v")) & (c1 == ord("n")) & (buf[np.minimum(starts + 2, buf.size - 1)] == 32)
    for i in np.flatnonzero(~(is_v | is_vt | is_vn | is_f) & (ends > starts)):
        # comments, groups and materials are skipped; any other statement goes to trimesh
        words = data[starts[i]:ends[i]].split(None, 1)
        if words and not (words[0].startswith(b"#") or words[0] in _OBJ_SKIP):
            return None
    if not is_f.any():
        return None
    v = _numbers(buf, starts[is_v] + 1, ends[is_v], 3)  # "v x y z r g b" (colours) goes to trimesh
    vt = _numbers(buf, starts[is_vt] + 2, ends[is_vt], None) if is_vt.any() else None
    vn = _numbers(buf, starts[is_vn] + 2, ends[is_vn], 3) if is_vn.any() else None
    if v is None or (is_vt.any() and vt is None) or (is_vn.any() and vn is None):
        return None
    parsed = _faces(buf, starts[is_f] + 1, ends[is_f])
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
    keys = np.stack([a for a in (vi, ti, ni) if a is not None], axis=1)
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    out = {"vertices": v[uniq[:, 0]], "normals": None, "uv": None, "colors": None}
    if ti is not None:
        out["uv"] = vt[uniq[:, 1], :2]
    if ni is not None:
        out["normals"] = vn[uniq[:, -1]]
    out["faces"] = _fan_ragged(inverse.reshape(-1), corners)
    return out


def _fan_ragged(corner_vertex: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Polygons of `corners[i]` consecutive entries of corner_vertex -> fan triangles (0, j, j + 1)."""
    first = np.cumsum(corners) - corners
    ntri = corners - 2
    poly = np.repeat(np.arange(len(corners)), ntri)
    j = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri) + 1
    base = first[poly]
    return corner_vertex[np.stack([base, base + j, base + j + 1], axis=1)].astype(np.int64)


def _select(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Bytes [start, end] of each line (its text and the newline at `end`), concatenated."""
    mark = np.zeros(buf.size + 1, np.int32)
    np.add.at(mark, starts, 1)
    np.add.at(mark, ends + 1, -1)
    return buf[np.cumsum(mark[:-1]) > 0]


def _token_starts(text: np.ndarray) -> np.ndarray:
    gap = (text == 32) | (text == 9) | (text == 10)
    return ~gap & np.concatenate([[True], gap[:-1]])


def _per_line(text: np.ndarray, flags: np.ndarray, lines: int) -> np.ndarray:
    """How many flagged bytes each newline-terminated line of `text` holds."""
    line = np.cumsum(text == 10) - (text == 10)
    return np.bincount(line[flags], minlength=lines)


def _parse(text: np.ndarray, expected: int) -> np.ndarray | None:
    """The whitespace-separated numbers of `text`, when there are exactly `expected` of them."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            values = np.fromstring(text.tobytes().decode("ascii"), sep=" ")
        except (ValueError, UnicodeDecodeError):
            return None
    return values if values.size == expected else None


def _numbers(buf, starts, ends, per_line) -> np.ndarray | None:
    """(lines, k) float64 numbers of the lines after their keyword, when every line holds the
    same count k (`per_line` when given); None otherwise."""
    text = _select(buf, starts, ends)
    counts = _per_line(text, _token_starts(text), len(starts))
    k = int(counts[0])
    if k == 0 or (counts != k).any() or (per_line is not None and k != per_line):
        return None
    values = _parse(text, k * len(starts))
    return None if values is None else values.reshape(-1, k)


def _faces(buf, starts, ends):
    """Face lines -> ((corners, k) int64 one-based indices, layout, corners per face), or None
    unless every corner has the same layout and every face at least 3 corners."""
    text = _select(buf, starts, ends)
    tok = _token_starts(text)
    corners = _per_line(text, tok, len(starts))
    n = int(corners.sum())
    if n == 0 or (corners < 3).any():
        return None
    token = np.cumsum(tok) - 1
    slash = text == ord("/")
    per_token = np.bincount(token[slash], minlength=n)
    double = slash[1:] & slash[:-1]
    doubles = np.bincount(token[1:][double], minlength=n)
    key = (int(per_token[0]), bool(doubles[0]))
    if key not in _OBJ_LAYOUTS or (per_token != key[0]).any() or (doubles != doubles[0]).any() or doubles[0] > 1:
        return None
    k = _OBJ_LAYOUTS[key]
    spaced = np.where(slash, np.uint8(32), text)
    values = _parse(spaced, n * k)
    if values is None or not (values == np.round(values)).all():
        return None
    layout = {(0, False): "v", (1, False): "v/vt", (2, True): "v//vn", (2, False): "v/vt/vn"}[key]
    return values.reshape(n, k).astype(np.int64), layout, corners
