"""What is wrong with a mesh file, in the file's own terms ("the GLB ends after its 12-byte header:
no JSON chunk", "the PLY header has no end_header line", "accessor 0 names bufferView 99; the file
has 3"): checked before a file is parsed, so that no parser's exception text ever reaches a user.
Each check returns None when it finds nothing wrong.
"""

from __future__ import annotations

import base64
import json
import os
import re
import struct
from urllib.parse import unquote

import numpy as np

_PLY_TYPES = {"char": 1, "int8": 1, "uchar": 1, "uint8": 1, "short": 2, "int16": 2, "ushort": 2, "uint16": 2,
              "int": 4, "int32": 4, "uint": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}
_PLY_CODES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2", "ushort": "u2",
              "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4", "float": "f4",
              "float32": "f4", "double": "f8", "float64": "f8"}
_GLTF_SIZES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
_GLTF_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def problem(path: str) -> str | None:
    """What is wrong with the file at path, or None (nothing this module checks)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError:
        return None
    suffix = os.path.splitext(path)[1].lower()
    try:
        if suffix == ".ply":
            return ply_problem(data)
        if suffix == ".glb":
            return glb_problem(data, os.path.dirname(path))
        if suffix == ".gltf":
            return gltf_problem(data, os.path.dirname(path))
        if suffix == ".obj":
            return obj_problem(data)
    except Exception:  # noqa: BLE001 - a check that trips over the bytes says nothing, the caller words it
        return None
    return None


# -- PLY -------------------------------------------------------------------------------------------

def ply_problem(data: bytes) -> str | None:
    if not data.startswith(b"ply"):
        return "not a PLY file (it does not start with 'ply')"
    end = data.find(b"end_header")
    if end < 0:
        return "the PLY header has no end_header line"
    nl = data.find(b"\n", end)
    if nl < 0:
        return "the PLY file ends on its end_header line: it has no data"
    fmt, elements = None, []
    for line in data[:end].decode("latin-1").splitlines()[1:]:
        parts = line.split()
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        if parts[0] == "format":
            fmt = parts[1] if len(parts) > 1 else None
        elif parts[0] == "element":
            if len(parts) < 3 or not parts[2].isdigit():
                return f"the PLY header's line {line.strip()!r} gives no element count"
            elements.append((parts[1], int(parts[2]), []))
        elif parts[0] == "property":
            if not elements:
                return "the PLY header has a property before any element"
            elements[-1][2].append(parts[1:])
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        return f"the PLY header names format {fmt!r} (ascii, binary_little_endian or binary_big_endian)"
    body = data[nl + 1:]
    counts = {name: n for name, n, _ in elements}
    if "vertex" not in counts:
        return "the PLY header declares no vertex element"
    if fmt == "ascii":
        tokens = body.split()
        need = 0
        for name, n, props in elements:
            if all(p[0] != "list" for p in props):
                need += n * len(props)
            else:
                need += n * 4  # at least a count and three indices
            if len(tokens) < need:
                return (f"the PLY's data ends inside its {name} element: the header promises {n:,} {name}"
                        f"{'es' if name.endswith('x') else 's'}, the data has {len(tokens):,} numbers in all")
        return None
    order = "<" if fmt == "binary_little_endian" else ">"
    pos = 0
    for name, n, props in elements:
        if all(p[0] != "list" for p in props):
            try:
                size = sum(_PLY_TYPES[p[0]] for p in props)
            except KeyError:
                return f"the PLY's {name} element has a property of unknown type"
            if pos + n * size > len(body):
                return (f"the PLY file ends inside its {name} data: the header promises {n:,} × {size} bytes, "
                        f"the file has {len(body) - pos:,} bytes after the previous elements")
            if name == "vertex":
                dt = np.dtype([(f"p{i}", order + _PLY_CODES[p[0]]) for i, p in enumerate(props)])
                arr = np.frombuffer(body, dt, n, pos)
                names = [p[-1] for p in props]
                for axis in ("x", "y", "z"):
                    if axis in names:
                        col = arr[f"p{names.index(axis)}"].astype(np.float64)
                        if not np.isfinite(col).all():
                            return f"the PLY's vertex {axis} coordinates hold NaN or Inf"
                        if np.abs(col).max(initial=0.0) > 1e150:
                            return (f"the PLY's vertex coordinates reach {np.abs(col).max():.3g}: beyond what a bake "
                                    "can square and add (at most 1e150)")
            pos += n * size
            continue
        list_props = [p for p in props if p[0] == "list"]
        if len(props) != 1 or len(list_props[0]) < 4:
            return None  # a face element with more than its index list: left to the reader
        _, ctype, itype, _ = list_props[0][:4]
        cs, isz = _PLY_TYPES.get(ctype), _PLY_TYPES.get(itype)
        if cs is None or isz is None:
            return f"the PLY's {name} list has a type the format does not define"
        nv = counts["vertex"]
        # the usual layout, every face a triangle: one strided view
        tri = np.dtype([("n", order + _PLY_CODES[ctype]), ("i", order + _PLY_CODES[itype], (3,))])
        if n and len(body) - pos >= n * tri.itemsize:
            faces = np.frombuffer(body, tri, n, pos)
            if (faces["n"] == 3).all():
                idx = faces["i"].astype(np.int64)
                bad = np.flatnonzero(((idx < 0) | (idx >= nv)).any(axis=1))
                if len(bad):
                    k = int(bad[0])
                    v = int(idx[k][(idx[k] < 0) | (idx[k] >= nv)][0])
                    return f"face {k:,} names vertex {v:,}; the file has {nv:,} vertices"
                pos += n * tri.itemsize
                continue
        for k in range(min(n, 100_000)):  # mixed polygons: walked, as far as needed to say what is wrong
            if pos + cs > len(body):
                return (f"the PLY file ends inside its {name} data: {k:,} of the {n:,} {name}s the header "
                        "promises are there")
            m = int(np.frombuffer(body, order + _PLY_CODES[ctype], 1, pos)[0])
            pos += cs
            if pos + m * isz > len(body):
                return (f"the PLY file ends inside its {name} data: {k:,} of the {n:,} {name}s the header "
                        "promises are there")
            if name == "face" and m:
                idx = np.frombuffer(body, order + _PLY_CODES[itype], m, pos).astype(np.int64)
                bad = idx[(idx < 0) | (idx >= nv)]
                if len(bad):
                    return f"face {k:,} names vertex {int(bad[0]):,}; the file has {nv:,} vertices"
            pos += m * isz
        if n > 100_000:
            return None
    return None


# -- OBJ -------------------------------------------------------------------------------------------

def obj_problem(data: bytes) -> str | None:
    nv = nt = nn = 0
    for no, raw in enumerate(data.splitlines(), start=1):
        line = raw.strip()
        if line.startswith(b"v "):
            nv += 1
            try:
                xyz = [float(t) for t in line.split()[1:4]]
            except ValueError:
                return f"line {no}: a vertex whose coordinates are not numbers"
            if len(xyz) < 3:
                return f"line {no}: a vertex with fewer than 3 coordinates"
            if not np.isfinite(xyz).all():
                return f"line {no}: a vertex coordinate is NaN or Inf"
            if max(abs(x) for x in xyz) > 1e150:
                return f"line {no}: a vertex coordinate of {max(abs(x) for x in xyz):.3g}, beyond what a bake can " \
                       "square and add (at most 1e150)"
        elif line.startswith(b"vt "):
            nt += 1
        elif line.startswith(b"vn "):
            nn += 1
        elif line.startswith(b"f "):
            refs = line.split()[1:]
            if len(refs) < 3:
                return f"line {no}: a face of {len(refs)} corner{'s' if len(refs) != 1 else ''}"
            for ref in refs:
                for which, (count, word) in enumerate(((nv, "vertex"), (nt, "texture coordinate"), (nn, "normal"))):
                    fields = ref.split(b"/")
                    if which >= len(fields) or not fields[which]:
                        continue
                    try:
                        i = int(fields[which])
                    except ValueError:
                        return f"line {no}: a face corner {ref.decode('latin-1')!r} that is not an index"
                    if i == 0 or abs(i) > count:
                        return (f"line {no}: a face refers to a {word} ({i}) the file does not have: it has "
                                f"{count:,} before it" +
                                (" (OBJ counts from 1)" if i == 0 else ""))
    return None


# -- glTF ------------------------------------------------------------------------------------------

def glb_problem(data: bytes, folder: str) -> str | None:
    if len(data) < 12:
        return f"the GLB ends inside its 12-byte header ({len(data)} bytes)"
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != 0x46546C67:
        return "not a GLB file (it does not start with 'glTF')"
    if version != 2:
        return f"the GLB is version {version}; bakery reads glTF 2"
    if len(data) == 12:
        return "the GLB ends after its 12-byte header: no JSON chunk"
    if length > len(data):
        return f"the GLB's header says it is {length:,} bytes; the file has {len(data):,}"
    if len(data) < 20:
        return "the GLB ends inside its JSON chunk's header"
    jlen, jtype = struct.unpack_from("<II", data, 12)
    if jtype != 0x4E4F534A:
        return "the GLB's first chunk is not its JSON chunk"
    if 20 + jlen > len(data):
        return f"the GLB's JSON chunk says {jlen:,} bytes; the file has {len(data) - 20:,} after its headers"
    binary = None
    if len(data) >= 28 + jlen:
        blen, btype = struct.unpack_from("<II", data, 20 + jlen)
        if btype == 0x004E4942:
            if 28 + jlen + blen > len(data):
                return f"the GLB's binary chunk says {blen:,} bytes; the file has {len(data) - 28 - jlen:,}"
            binary = data[28 + jlen:28 + jlen + blen]
    try:
        doc = json.loads(data[20:20 + jlen].decode("utf-8"))
    except UnicodeDecodeError as exc:
        return f"the GLB's JSON chunk is not UTF-8 text (byte {exc.start:,})"
    except json.JSONDecodeError as exc:
        return f"the GLB's JSON chunk is not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg.lower()})"
    return document_problem(doc, binary, folder, glb=True)


def gltf_problem(data: bytes, folder: str) -> str | None:
    try:
        doc = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        return f"the glTF file is not UTF-8 text (byte {exc.start:,})"
    except json.JSONDecodeError as exc:
        return f"the glTF file is not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg.lower()})"
    return document_problem(doc, None, folder, glb=False)


def uri_problem(uri, what: str) -> str | None:
    """Buffers and images are read from data URIs and paths relative to the file only."""
    if not isinstance(uri, str):
        return f"{what} has a uri that is not a string"
    if uri.startswith("data:"):
        return None
    if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*://", uri) or uri.startswith("//"):
        return f"{what} names a URL ({uri[:80]}): bakery reads only data URIs and paths relative to the file"
    path = unquote(uri)
    if os.path.isabs(path) or re.match(r"^[A-Za-z]:[\\/]", path):
        return f"{what} names an absolute path ({path[:80]}): bakery reads only data URIs and paths relative to the file"
    return None


def _list(doc, key):
    v = doc.get(key, [])
    return v if isinstance(v, list) else None


def document_problem(doc, binary: bytes | None, folder: str, *, glb: bool) -> str | None:
    if not isinstance(doc, dict):
        return "the glTF document is not a JSON object"
    for key in ("accessors", "bufferViews", "buffers", "meshes", "nodes", "scenes", "images"):
        if _list(doc, key) is None:
            return f"the glTF document's {key} is not a list"
    accessors, views, buffers = doc.get("accessors", []), doc.get("bufferViews", []), doc.get("buffers", [])
    meshes, nodes = doc.get("meshes", []), doc.get("nodes", [])
    sizes = []
    for i, b in enumerate(buffers):
        if not isinstance(b, dict) or not isinstance(b.get("byteLength"), int) or b["byteLength"] < 0:
            return f"buffer {i} has no byteLength"
        if "uri" in b:
            bad = uri_problem(b["uri"], f"buffer {i}")
            if bad:
                return bad
            if b["uri"].startswith("data:"):
                try:
                    have = len(base64.b64decode(b["uri"].split(",", 1)[1], validate=False))
                except (ValueError, IndexError):
                    return f"buffer {i}'s data URI is not base64"
            else:
                p = os.path.join(folder, unquote(b["uri"]))
                if not os.path.isfile(p):
                    return f"buffer {i} names {b['uri']}, which is not there"
                have = os.path.getsize(p)
        elif glb and i == 0:
            if binary is None:
                return "buffer 0 is the GLB's binary chunk, and the GLB has none"
            have = len(binary)
        else:
            return f"buffer {i} has no uri"
        if b["byteLength"] > have:
            return f"buffer {i} says {b['byteLength']:,} bytes; its data has {have:,}"
        sizes.append(b["byteLength"])
    for i, v in enumerate(views):
        if not isinstance(v, dict):
            return f"bufferView {i} is not an object"
        b = v.get("buffer")
        if not isinstance(b, int) or not 0 <= b < len(buffers):
            return f"bufferView {i} names buffer {b!r}; the file has {len(buffers)}"
        off, ln = v.get("byteOffset", 0), v.get("byteLength")
        if not isinstance(off, int) or not isinstance(ln, int) or off < 0 or ln < 0:
            return f"bufferView {i} has no valid byteOffset and byteLength"
        if off + ln > sizes[b]:
            return f"bufferView {i} runs past the end of buffer {b} (bytes {off:,}..{off + ln:,} of {sizes[b]:,})"
    for i, a in enumerate(accessors):
        if not isinstance(a, dict):
            return f"accessor {i} is not an object"
        if "bufferView" not in a:
            continue  # all zeros (sparse accessors are refused by the reader)
        bv = a["bufferView"]
        if not isinstance(bv, int) or not 0 <= bv < len(views):
            return f"accessor {i} names bufferView {bv!r}; the file has {len(views)}"
        comp, typ, count = a.get("componentType"), a.get("type"), a.get("count")
        if comp not in _GLTF_SIZES:
            return f"accessor {i} has componentType {comp!r}, which glTF does not define"
        if typ not in _GLTF_WIDTH:
            return f"accessor {i} has type {typ!r}, which glTF does not define"
        if not isinstance(count, int) or count < 0:
            return f"accessor {i} has no valid count"
        elem = _GLTF_SIZES[comp] * _GLTF_WIDTH[typ]
        stride = views[bv].get("byteStride", elem) or elem
        off = a.get("byteOffset", 0)
        if not isinstance(off, int) or off < 0:
            return f"accessor {i} has a byteOffset that is not a count of bytes"
        need = off + (stride * (count - 1) + elem if count else 0)
        if need > views[bv]["byteLength"]:
            return (f"accessor {i} needs {need:,} bytes of bufferView {bv} ({count:,} × {typ} from offset {off:,}); "
                    f"the view has {views[bv]['byteLength']:,}")
    for m, mesh in enumerate(meshes):
        prims = mesh.get("primitives", []) if isinstance(mesh, dict) else None
        if not isinstance(prims, list):
            return f"mesh {m} has no primitives list"
        for p, prim in enumerate(prims):
            if not isinstance(prim, dict):
                return f"mesh {m} primitive {p} is not an object"
            attrs = prim.get("attributes", {})
            if not isinstance(attrs, dict):
                return f"mesh {m} primitive {p} has no attributes object"
            for name, k in list(attrs.items()) + ([("indices", prim["indices"])] if "indices" in prim else []):
                if not isinstance(k, int) or not 0 <= k < len(accessors):
                    return f"mesh {m} primitive {p} names accessor {k!r} for its {name}; the file has {len(accessors)}"
            if "indices" in prim and "POSITION" in attrs:
                bad = _index_problem(doc, binary, folder, prim["indices"], accessors[attrs["POSITION"]].get("count", 0))
                if bad:
                    return f"mesh {m} primitive {p}: {bad}"
    for n, node in enumerate(nodes):
        if not isinstance(node, dict):
            return f"node {n} is not an object"
        for c in node.get("children", []) if isinstance(node.get("children", []), list) else [None]:
            if not isinstance(c, int) or not 0 <= c < len(nodes):
                return f"node {n} names child {c!r}; the file has {len(nodes)} nodes"
        if "mesh" in node and (not isinstance(node["mesh"], int) or not 0 <= node["mesh"] < len(meshes)):
            return f"node {n} names mesh {node['mesh']!r}; the file has {len(meshes)}"
        for key, width in (("matrix", 16), ("translation", 3), ("rotation", 4), ("scale", 3)):
            if key in node:
                vals = node[key]
                if not isinstance(vals, list) or len(vals) != width or not all(
                        isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals):
                    return f"node {n}'s {key} is not {width} numbers"
                if not np.isfinite(vals).all() or np.abs(vals).max(initial=0) > 1e150:
                    return f"node {n}'s {key} holds numbers beyond float range"
    cycle = _cycle(nodes)
    if cycle is not None:
        return f"node {cycle} is its own ancestor: the node tree has a cycle"
    for s, scene in enumerate(doc.get("scenes", [])):
        for r in scene.get("nodes", []) if isinstance(scene, dict) else []:
            if not isinstance(r, int) or not 0 <= r < len(nodes):
                return f"scene {s} names node {r!r}; the file has {len(nodes)}"
    for i, img in enumerate(doc.get("images", [])):
        if isinstance(img, dict) and "uri" in img:
            bad = uri_problem(img["uri"], f"image {i}")
            if bad:
                return bad
    return None


def _cycle(nodes) -> int | None:
    state = [0] * len(nodes)  # 0 unseen, 1 on the stack, 2 done
    for start in range(len(nodes)):
        if state[start]:
            continue
        stack = [(start, iter(nodes[start].get("children", [])))]
        state[start] = 1
        while stack:
            n, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[n] = 2
                stack.pop()
            elif state[nxt] == 1:
                return nxt
            elif state[nxt] == 0:
                state[nxt] = 1
                stack.append((nxt, iter(nodes[nxt].get("children", []))))
    return None


def _index_problem(doc, binary, folder, k, n_vertices) -> str | None:
    """A primitive's indices that name vertices it does not have."""
    a = doc["accessors"][k]
    if "bufferView" not in a or a.get("componentType") not in (5121, 5123, 5125):
        return None
    v = doc["bufferViews"][a["bufferView"]]
    b = doc["buffers"][v["buffer"]]
    if "uri" in b and b["uri"].startswith("data:"):
        data = base64.b64decode(b["uri"].split(",", 1)[1])
    elif "uri" in b:
        with open(os.path.join(folder, unquote(b["uri"])), "rb") as fh:
            data = fh.read()
    else:
        data = binary or b""
    dtype = {5121: "<u1", 5123: "<u2", 5125: "<u4"}[a["componentType"]]
    idx = np.frombuffer(data, dtype, a["count"], v.get("byteOffset", 0) + a.get("byteOffset", 0))
    if len(idx) and int(idx.max()) >= n_vertices:
        return f"accessor {k} (its indices) names vertex {int(idx.max()):,}; the primitive has {n_vertices:,}"
    return None
