"""The numpy readers of plain PLY / OBJ give what trimesh gives, and step aside otherwise."""

import os

import numpy as np
import pytest

import bakery.mesh as mesh_mod
from bakery.io.readers import read_plain
from bakery.mesh import Mesh, load_mesh, save_ply

DATA = os.path.join(os.path.dirname(__file__), "data")


def _through_trimesh(path, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(mesh_mod, "_read_plain", lambda *a: None)
        return load_mesh(path)


def _triangles(mesh: Mesh) -> np.ndarray:
    """Each triangle as one row of its corners' (position, uv, normal), rotated so that the
    smallest corner comes first (orientation kept), rows sorted: order-free comparison."""
    parts = [mesh.vertices] + [a for a in (mesh.uv, mesh.normals, mesh.colors) if a is not None]
    corner = np.concatenate(parts, axis=1)[mesh.faces]  # (F, 3, k)
    first = np.array([min(range(3), key=lambda c: tuple(t[c])) for t in np.round(corner, 9)])
    rolled = np.stack([np.roll(t, -f, axis=0) for t, f in zip(corner, first)])
    rows = rolled.reshape(len(rolled), -1)
    return rows[np.lexsort(np.round(rows, 9).T[::-1])]


def _same(a: Mesh, b: Mesh):
    assert (a.uv is None) == (b.uv is None)
    assert (a.normals is None) == (b.normals is None)
    assert (a.colors is None) == (b.colors is None)
    assert a.faces.shape == b.faces.shape
    np.testing.assert_allclose(_triangles(a), _triangles(b), atol=1e-12)


def _write(path, text):
    with open(path, "w", newline="") as fh:
        fh.write(text)
    return path


QUAD_GRID = """# two quads and a pentagon, with groups and materials
mtllib none.mtl
o thing
v 0 0 0
v 1 0 0
v 1 1 0.2
v 0 1 0
v 2 0 0
v 2 1 0.1
v 3 0.5 0
vt 0 0
vt 0.5 0
vt 0.5 1
vt 0 1
vt 1 0
vt 1 1
vt 1 0.5
vn 0 0 1
vn 0 0.1 1
g part
usemtl skin
s 1
f 1/1/1 2/2/1 3/3/2 4/4/2
f 2/2/1 5/5/1 6/6/2 3/3/2
f 5/5/1 7/7/1 6/6/2 3/3/2 2/2/1
"""


@pytest.mark.parametrize("layout", ["v/vt/vn", "v/vt", "v//vn", "v"])
def test_obj_layouts_and_polygons_match_trimesh(tmp_path, monkeypatch, layout):
    def corner(tok):
        v, t, n = tok.split("/")
        return {"v/vt/vn": tok, "v/vt": f"{v}/{t}", "v//vn": f"{v}//{n}", "v": v}[layout]

    lines = [" ".join(["f"] + [corner(t) for t in ln.split()[1:]]) if ln.startswith("f ") else ln
             for ln in QUAD_GRID.splitlines()]
    path = _write(tmp_path / "grid.obj", "\r\n".join(lines) + "\r\n")  # CRLF as Windows tools write it
    assert read_plain(str(path)) is not None
    fast = load_mesh(path)
    assert fast.n_faces == 2 + 2 + 3
    _same(fast, _through_trimesh(path, monkeypatch))


def test_obj_with_objects_in_blocks_matches_trimesh(tmp_path, monkeypatch):
    # two objects, each with its own v / vt / vn / f blocks: lines of a kind are not contiguous
    second = QUAD_GRID.replace("o thing", "o other").replace("mtllib none.mtl\n", "")
    second = "\n".join(ln if not ln.startswith("f ") else "f " + " ".join(
        "/".join(str(int(i) + off) for i, off in zip(tok.split("/"), (7, 7, 2))) for tok in ln.split()[1:])
        for ln in second.splitlines())
    path = _write(tmp_path / "two.obj", QUAD_GRID + second + "\n")
    assert read_plain(str(path)) is not None
    fast = load_mesh(path)
    assert fast.n_faces == 14
    _same(fast, _through_trimesh(path, monkeypatch))


@pytest.mark.parametrize("name", ["spot_triangulated.obj", "xatlas_sphere_low.obj"])
def test_shipped_objs_match_trimesh(monkeypatch, name):
    path = os.path.join(DATA, name)
    assert read_plain(path) is not None
    _same(load_mesh(path), _through_trimesh(path, monkeypatch))


def _grid(n=6, *, quads=False):
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    v = np.stack([x.ravel(), y.ravel(), 0.1 * np.sin(3 * x.ravel())], axis=1)
    i = np.arange(n * n).reshape(n, n)
    a, b, c, d = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, 1:].ravel(), i[1:, :-1].ravel()
    q = np.stack([a, b, c, d], axis=1)
    return v, q if quads else np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])


def _ply(path, v, f, *, order="<", vtype="f4", normals=None, uv=None, colors=None, uv_names=("s", "t")):
    cols = [("x", vtype), ("y", vtype), ("z", vtype)]
    if normals is not None:
        cols += [("nx", vtype), ("ny", vtype), ("nz", vtype)]
    if uv is not None:
        cols += [(uv_names[0], vtype), (uv_names[1], vtype)]
    if colors is not None:
        cols += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    cols += [("quality", vtype)]  # a property trimesh and bakery both ignore
    rec = np.zeros(len(v), [(c, order + t) for c, t in cols])
    rec["x"], rec["y"], rec["z"] = v.T
    if normals is not None:
        rec["nx"], rec["ny"], rec["nz"] = normals.T
    if uv is not None:
        rec[uv_names[0]], rec[uv_names[1]] = uv.T
    if colors is not None:
        rec["red"], rec["green"], rec["blue"] = colors.T
    k = f.shape[1]
    frec = np.zeros(len(f), [("n", "u1"), ("i", order + "i4", (k,))])
    frec["n"], frec["i"] = k, f
    names = {"f4": "float", "f8": "double", "u1": "uchar"}
    header = ["ply", f"format binary_{'little' if order == '<' else 'big'}_endian 1.0", "comment made by a test",
              f"element vertex {len(v)}", *[f"property {names[t]} {c}" for c, t in cols],
              f"element face {len(f)}", "property list uchar int vertex_indices", "end_header"]
    with open(path, "wb") as fh:
        fh.write(("\n".join(header) + "\n").encode())
        fh.write(rec.tobytes())
        fh.write(frec.tobytes())
    return path


@pytest.mark.parametrize("case", ["plain", "normals", "uv", "colors", "quads", "big-endian double", "u-v names"])
def test_binary_ply_matches_trimesh(tmp_path, monkeypatch, case):
    v, f = _grid(quads=case == "quads")
    n = np.tile([0.0, 0.6, 0.8], (len(v), 1))
    uv = v[:, :2] * 0.9
    kw = {"normals": dict(normals=n), "uv": dict(uv=uv), "colors": dict(colors=(v * 200).astype(np.uint8)),
          "big-endian double": dict(order=">", vtype="f8", normals=n), "u-v names": dict(uv=uv, uv_names=("u", "v"))}
    path = _ply(tmp_path / "m.ply", v, f, **kw.get(case, {}))
    assert read_plain(str(path)) is not None
    fast = load_mesh(path)
    _same(fast, _through_trimesh(path, monkeypatch))


def test_bakery_ply_round_trip(tmp_path):
    v, f = _grid()
    m = Mesh(vertices=v, faces=f, normals=np.tile([0.0, 0.0, 1.0], (len(v), 1)), uv=v[:, :2])
    save_ply(tmp_path / "m.ply", m)
    back = load_mesh(tmp_path / "m.ply")
    np.testing.assert_array_equal(back.faces, f)
    np.testing.assert_allclose(back.vertices, v, atol=1e-7)
    np.testing.assert_allclose(back.uv, m.uv, atol=1e-7)


@pytest.mark.parametrize("text", [
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",  # relative indices
    "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n",  # vertex colours
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2 3\n",  # mixed corner layouts
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nf 1 2 3\n",  # a polyline
])
def test_unusual_obj_goes_to_trimesh(tmp_path, text):
    path = _write(tmp_path / "odd.obj", text)
    assert read_plain(str(path)) is None
    assert load_mesh(path).n_faces == 1


def test_ascii_ply_goes_to_trimesh(tmp_path):
    path = _write(tmp_path / "a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                  "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    assert read_plain(str(path)) is None
    assert load_mesh(path).n_faces == 1


def test_truncated_ply_is_a_clear_error(tmp_path):
    v, f = _grid()
    path = _ply(tmp_path / "t.ply", v, f)
    data = open(path, "rb").read()
    with open(path, "wb") as fh:
        fh.write(data[:-40])
    assert read_plain(str(path)) is None
    with pytest.raises(mesh_mod.InputError):
        load_mesh(path)


@pytest.mark.parametrize("name", ["NormalTangentTest.glb", "NormalTangentMirrorTest.glb"])
def test_khronos_glb_matches_trimesh(monkeypatch, name):
    path = os.path.join(DATA, name)
    from bakery.io.readers import read_gltf
    from bakery.mesh import _gltf_document

    assert read_gltf(*_gltf_document(path)) is not None
    fast = load_mesh(path, texture=False)
    slow = _through_trimesh(path, monkeypatch)
    _same(fast, slow)
    assert (fast.tangents is None) == (slow.tangents is None)
    if fast.tangents is not None:
        np.testing.assert_allclose(_triangles_of(fast, fast.tangents), _triangles_of(slow, slow.tangents), atol=1e-12)


def _triangles_of(mesh: Mesh, attr: np.ndarray) -> np.ndarray:
    return _triangles(Mesh(vertices=mesh.vertices, faces=mesh.faces, uv=attr))


def _gltf_scene(tmp_path, nodes, *, name="scene.gltf", extra=None):
    """A .gltf with one quad mesh (positions, normals, UVs, uint16 indices in one buffer) and
    the given node hierarchy."""
    import base64
    import json

    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.3], [0, 1, 0]], np.float32)
    nrm = np.tile(np.float32([0, 0, 1]), (4, 1))
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint16)
    blob = pos.tobytes() + nrm.tobytes() + uv.tobytes() + idx.tobytes()
    views = [dict(buffer=0, byteOffset=0, byteLength=48), dict(buffer=0, byteOffset=48, byteLength=48),
             dict(buffer=0, byteOffset=96, byteLength=32), dict(buffer=0, byteOffset=128, byteLength=12)]
    acc = [dict(bufferView=0, componentType=5126, count=4, type="VEC3", min=[0, 0, 0], max=[1, 1, 0.3]),
           dict(bufferView=1, componentType=5126, count=4, type="VEC3"),
           dict(bufferView=2, componentType=5126, count=4, type="VEC2"),
           dict(bufferView=3, componentType=5123, count=6, type="SCALAR")]
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes,
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3,
                                       "material": 0}]}],
           "materials": [{"pbrMetallicRoughness": {"metallicFactor": 0.0}}],
           "accessors": acc, "bufferViews": views,
           "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                        + base64.b64encode(blob).decode()}]}
    doc.update(extra or {})
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def test_gltf_node_transforms_match_trimesh(tmp_path, monkeypatch):
    # a root with TRS (a rotation, a mirroring scale) and two instances of the mesh below it,
    # one by matrix (column-major) and one by translation
    nodes = [
        {"children": [1, 2], "rotation": [0.0, 0.3826834, 0.0, 0.9238795], "scale": [1.0, -2.0, 0.5],
         "translation": [5.0, 0.0, -1.0]},
        {"mesh": 0, "matrix": [1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0.5, 0.25, 2.0, 1]},
        {"mesh": 0, "translation": [0.0, 3.0, 0.0]},
    ]
    path = _gltf_scene(tmp_path, nodes)
    from bakery.io.readers import read_gltf
    from bakery.mesh import _gltf_document

    assert len(read_gltf(*_gltf_document(str(path)))) == 2
    fast = load_mesh(path)
    assert fast.n_faces == 4
    _same(fast, _through_trimesh(path, monkeypatch))


def test_gltf_with_required_extension_goes_to_trimesh(tmp_path):
    from bakery.io.readers import read_gltf
    from bakery.mesh import _gltf_document

    path = _gltf_scene(tmp_path, [{"mesh": 0}], extra={"extensionsRequired": ["KHR_draco_mesh_compression"],
                                                        "extensionsUsed": ["KHR_draco_mesh_compression"]})
    assert read_gltf(*_gltf_document(str(path))) is None
