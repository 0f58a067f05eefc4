"""Seeded mutations of small mesh files (OBJ, binary and ASCII PLY, GLB, glTF with its buffer in a
data URI) for the fuzz test: truncations, byte flips, inflated counts (PLY headers, glTF
accessors, bufferViews and buffers), NaN / Inf / huge coordinates (1e308 in text and doubles, float32's largest in GLB buffers), zero and huge indices, cycles
in the node tree, non-UTF-8 bytes."""

from __future__ import annotations

import base64
import json
import re
import struct

import numpy as np


def seeds(tmp) -> dict[str, bytes]:
    """{name: bytes} of the unmutated files: a 2 x 2-quad plane (8 triangles) with normals and UVs."""
    from bakery.io.export import save_glb
    from bakery.mesh import Mesh, save_obj, save_ply

    s = np.linspace(0.0, 1.0, 3)
    X, Y = np.meshgrid(s, s)
    V = np.stack([X.ravel(), Y.ravel(), 0.05 * np.sin(3 * X.ravel())], 1)
    F = []
    for i in range(2):
        for j in range(2):
            a = i * 3 + j
            F += [[a, a + 1, a + 4], [a, a + 4, a + 3]]
    mesh = Mesh(vertices=V, faces=np.array(F), normals=np.tile([0.0, 0.0, 1.0], (9, 1)), uv=V[:, :2].copy())
    out = {}
    save_obj(tmp / "m.obj", mesh)
    save_ply(tmp / "m.ply", mesh)
    save_glb(tmp / "m.glb", mesh, None, None)
    for name in ("m.obj", "m.ply", "m.glb"):
        out[name] = (tmp / name).read_bytes()
    out["a.ply"] = _ascii_ply(V, np.array(F))
    out["m.gltf"] = _gltf_from_glb(out["m.glb"])
    return out


def _ascii_ply(V, F) -> bytes:
    head = (f"ply\nformat ascii 1.0\nelement vertex {len(V)}\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {len(F)}\nproperty list uchar int vertex_indices\nend_header\n")
    body = "".join(f"{x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in V) + "".join(f"3 {a} {b} {c}\n" for a, b, c in F)
    return (head + body).encode()


def _glb_parts(data: bytes) -> tuple[dict, bytes]:
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + n])
    binary = data[20 + n + 8:]
    return doc, binary


def _glb(doc: dict, binary: bytes) -> bytes:
    js = json.dumps(doc).encode()
    js += b" " * ((4 - len(js) % 4) % 4)
    binary += b"\0" * ((4 - len(binary) % 4) % 4)
    total = 12 + 8 + len(js) + 8 + len(binary)
    return (struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(js), 0x4E4F534A) + js
            + struct.pack("<II", len(binary), 0x004E4942) + binary)


def _gltf_from_glb(data: bytes) -> bytes:
    doc, binary = _glb_parts(data)
    doc["buffers"] = [{"byteLength": len(binary),
                       "uri": "data:application/octet-stream;base64," + base64.b64encode(binary).decode()}]
    return json.dumps(doc).encode()


def _doc_mutations(doc: dict, rng) -> dict:
    """One structural change to a glTF document."""
    doc = json.loads(json.dumps(doc))
    k = int(rng.integers(0, 9))
    if k == 0 and doc.get("accessors"):
        a = doc["accessors"][int(rng.integers(0, len(doc["accessors"])))]
        a["count"] = int(a["count"]) * int(rng.choice([2, 1000, 10 ** 9]))
    elif k == 1 and doc.get("bufferViews"):
        v = doc["bufferViews"][int(rng.integers(0, len(doc["bufferViews"])))]
        v["byteLength"] = int(v["byteLength"]) * 1000 + 7
    elif k == 2 and doc.get("accessors"):
        doc["accessors"][0]["bufferView"] = 99
    elif k == 3:
        doc["nodes"] = doc.get("nodes", []) + [{"children": [len(doc.get("nodes", []))]}]
        doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)  # a node that is its own child
    elif k == 4 and doc.get("nodes"):
        doc["nodes"][0]["children"] = [0]
    elif k == 5:
        doc["buffers"][0]["byteLength"] = int(doc["buffers"][0]["byteLength"]) * 100
    elif k == 6 and doc.get("accessors"):
        doc["accessors"][0]["byteOffset"] = 10 ** 12
    elif k == 7:
        doc["meshes"][0]["primitives"][0]["indices"] = 42
    else:
        doc["nodes"][0]["matrix"] = [1e308] * 16
    return doc


def mutate(name: str, data: bytes, rng) -> tuple[str, bytes]:
    """(what was done, the mutated bytes)."""
    kind = int(rng.integers(0, 7))
    if kind == 0:  # truncation
        cut = int(rng.integers(0, max(len(data), 1)))
        return f"truncated at {cut}", data[:cut]
    if kind == 1:  # byte flips
        b = bytearray(data)
        for _ in range(int(rng.integers(1, 8))):
            if b:
                b[int(rng.integers(0, len(b)))] = int(rng.integers(0, 256))
        return "bytes flipped", bytes(b)
    if kind == 2:  # non-UTF-8 bytes in the text parts
        b = bytearray(data)
        at = int(rng.integers(0, max(len(b), 1)))
        b[at:at] = b"\xff\xfe\xc3\x28"
        return "non-UTF-8 bytes", bytes(b)
    if name.endswith(".ply") and kind in (3, 4):
        text = data.decode("latin-1")
        which = "vertex" if kind == 3 else "face"
        n = int(rng.choice([0, 10 ** 6, 2 ** 31 - 1, 7]))
        return f"{which} count {n}", re.sub(rf"element {which} \d+", f"element {which} {n}", text, 1).encode("latin-1")
    if name.endswith(".obj") and kind in (3, 4, 5):
        text = data.decode()
        if kind == 3:
            val = str(rng.choice(["nan", "inf", "1e308", "-1e308"]))
            return f"a coordinate {val}", text.replace("v 0", f"v {val}", 1).encode()
        if kind == 4:
            idx = str(rng.choice(["0", "99999999", "-99999", "2147483648"]))
            return f"an index {idx}", re.sub(r"^f (\d+)", f"f {idx}", text, count=1, flags=re.M).encode()
        return "a face of one vertex", (text + "f 1\n").encode()
    if name.endswith(".ply") and kind == 5:
        return "coordinates of 1e308", data.replace(b"end_header\n", b"end_header\n", 1)[:-40] + struct.pack(
            "<d", 1e308) * 5
    if name.endswith((".glb", ".gltf")):
        if name.endswith(".glb"):
            doc, binary = _glb_parts(data)
        else:
            doc = json.loads(data)
            binary = None
        if kind == 6 and binary is not None:  # NaN / Inf / 1e308 positions in the binary chunk
            b = bytearray(binary)
            val = float(rng.choice([np.nan, np.inf, -np.inf, 3.4e38]))  # float32's largest, not 1e308
            for _ in range(3):
                at = int(rng.integers(0, max(len(b) // 4, 1))) * 4
                b[at:at + 4] = struct.pack("<f", val)
            return f"floats {val}", _glb(doc, bytes(b))
        doc = _doc_mutations(doc, rng)
        return "document changed", _glb(doc, binary) if binary is not None else json.dumps(doc).encode()
    cut = int(rng.integers(0, max(len(data), 1)))
    return f"truncated at {cut}", data[:cut]
