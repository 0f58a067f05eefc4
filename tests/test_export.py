"""low.glb and low.obj: what an engine imports computes the frames the bake encoded with."""

import json
import struct

import numpy as np
from conftest import DATA, angle_deg

from bakery.bake.tangents import mesh_tangents, mikktspace
from bakery.io.export import save_glb, save_obj_with_material, split_for_tangents
from bakery.mesh import load_mesh, with_normals


def read_glb(path):
    """A minimal glTF binary reader: (json, {attribute: array}, indices)."""
    data = open(path, "rb").read()
    magic, version, length = struct.unpack_from("<III", data, 0)
    assert magic == 0x46546C67 and version == 2 and length == len(data)
    jlen, jtype = struct.unpack_from("<II", data, 12)
    doc = json.loads(data[20:20 + jlen])
    blen, btype = struct.unpack_from("<II", data, 20 + jlen)
    binary = data[28 + jlen:28 + jlen + blen]
    sizes = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
    dtypes = {5126: np.float32, 5125: np.uint32}

    def accessor(i):
        a = doc["accessors"][i]
        v = doc["bufferViews"][a["bufferView"]]
        arr = np.frombuffer(binary, dtype=dtypes[a["componentType"]], count=a["count"] * sizes[a["type"]],
                            offset=v.get("byteOffset", 0))
        return arr.reshape(a["count"], sizes[a["type"]]) if sizes[a["type"]] > 1 else arr

    prim = doc["meshes"][0]["primitives"][0]
    attrs = {k: accessor(i) for k, i in prim["attributes"].items()}
    return doc, attrs, accessor(prim["indices"]).reshape(-1, 3), binary


def test_glb_tangents_are_mikktspace_of_its_own_data(tmp_path):
    low, _ = with_normals(load_mesh(f"{DATA}/xatlas_sphere_low.obj"))
    frames = mesh_tangents(low)
    mesh, tangents = split_for_tangents(low, frames.tangent, frames.sign)
    save_glb(tmp_path / "low.glb", mesh, tangents, b"\x89PNG fake")
    doc, attrs, idx, _ = read_glb(tmp_path / "low.glb")
    assert doc["materials"][0]["normalTexture"] == {"index": 0}
    assert doc["images"][0]["mimeType"] == "image/png"
    uv = attrs["TEXCOORD_0"].astype(np.float64).copy()
    uv[:, 1] = 1.0 - uv[:, 1]  # glTF V is flipped
    P, N = attrs["POSITION"].astype(np.float64), attrs["NORMAL"].astype(np.float64)
    # what a glTF viewer computes from the file, and what the file says
    r = mikktspace(P[idx], N[idx], uv[idx])
    T = attrs["TANGENT"][idx]
    assert angle_deg(r.tangent, T[..., :3]).max() < 0.01
    assert np.array_equal(r.sign, T[..., 3].astype(np.float64))
    # and both are the frames of the original low, corner by corner
    assert angle_deg(T[..., :3], frames.tangent).max() < 0.01
    assert np.array_equal(T[..., 3].astype(np.float64), frames.sign)


def test_obj_round_trips_positions_normals_uvs(tmp_path):
    low, _ = with_normals(load_mesh(f"{DATA}/xatlas_sphere_low.obj"))
    save_obj_with_material(tmp_path / "low.obj", low, "normal.png")
    back = load_mesh(tmp_path / "low.obj")
    assert "norm normal.png" in (tmp_path / "low.mtl").read_text()
    assert "mtllib low.mtl" in (tmp_path / "low.obj").read_text()
    assert np.allclose(back.vertices[back.faces], low.vertices[low.faces], atol=1e-7)
    assert np.allclose(back.uv[back.faces], low.uv[low.faces], atol=1e-7)
    assert np.allclose(back.normals[back.faces], low.normals[low.faces], atol=1e-6)
    a, b = mesh_tangents(low), mesh_tangents(back)
    assert angle_deg(a.tangent, b.tangent).max() < 0.01 and np.array_equal(a.sign, b.sign)
