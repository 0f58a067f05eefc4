"""Loading: glTF's V flip, scene transforms, polygons, and the tangents of a loaded GLB."""

import os

import numpy as np
import trimesh
from conftest import DATA, angle_deg

from bakery.bake.tangents import mesh_tangents
from bakery.mesh import load_mesh


def test_glb_uv_is_converted_to_the_obj_convention():
    """The GLB stores V flipped; loaded, its corners match the OBJ-convention oracle."""
    m = load_mesh(os.path.join(DATA, "NormalTangentTest.glb"))
    d = np.load(os.path.join(DATA, "NormalTangentTest.mikktspace.npz"))
    assert m.n_faces == len(d["corner_uv"])
    assert np.abs(m.uv[m.faces] - d["corner_uv"]).max() < 1e-6
    assert np.abs(m.vertices[m.faces] - d["corner_position"]).max() < 1e-6
    # and bakery's tangents on the file as loaded are Blender's
    r = mesh_tangents(m)
    assert (angle_deg(r.tangent, d["corner_tangent"]) < 0.1).mean() >= 0.999
    assert np.array_equal(r.sign, d["corner_sign"])


def test_scene_nodes_are_flattened_with_their_transforms(tmp_path):
    box = trimesh.creation.box()
    scene = trimesh.Scene()
    t1 = trimesh.transformations.translation_matrix([10, 0, 0])
    t2 = trimesh.transformations.scale_matrix(2.0) @ trimesh.transformations.translation_matrix([0, -5, 0])
    scene.add_geometry(box, transform=t1, geom_name="a", node_name="a")
    scene.add_geometry(box, transform=t2, geom_name="b", node_name="b")
    path = tmp_path / "scene.glb"
    scene.export(path)
    m = load_mesh(path)
    assert m.n_faces == 2 * len(box.faces)
    lo, hi = m.bounds()
    assert np.allclose(lo, [-1.0, -11.0, -1.0]) and np.allclose(hi, [10.5, 0.5, 1.0])


def test_mirroring_transform_keeps_faces_outward(tmp_path):
    box = trimesh.creation.box()
    scene = trimesh.Scene()
    scene.add_geometry(box, transform=np.diag([-1.0, 1, 1, 1]), geom_name="m", node_name="m")
    path = tmp_path / "mirrored.glb"
    scene.export(path)
    m = load_mesh(path)
    tri = m.vertices[m.faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (np.einsum("ij,ij->i", n, tri.mean(axis=1)) > 0).all()  # still pointing out of the box


def test_quads_are_triangulated(tmp_path):
    p = tmp_path / "quad.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n")
    m = load_mesh(p)
    assert m.n_faces == 2 and m.uv is not None
    assert np.allclose(m.uv[m.faces].reshape(-1, 2).min(axis=0), 0) and np.allclose(m.uv.max(axis=0), 1)
