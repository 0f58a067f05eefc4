"""FBX input (Assimp): Blender's FBX files of bakery's test scenes (tests/data/fbx, Y-up in
centimetres and Z-up in metres) bake what their OBJ versions bake; names, smoothing groups, UV
sets, units; bad FBX input fails in one line."""

import json
import os

import numpy as np
import pytest
from click.testing import CliRunner

from bakery.io.imageio import read_image
from bakery.mesh import load_mesh, save_obj
from bakery.scenes import join_parts, two_parts
from cli.main import cli

pytest.importorskip("assimp_py")
DATA = os.path.join(os.path.dirname(__file__), "data", "fbx")


def _fbx(name):
    return os.path.join(DATA, name)


def _bake(tmp_path, name, high, low, *extra):
    out = tmp_path / name
    r = CliRunner().invoke(cli, ["bake", str(high), "--low", str(low), "-o", str(out), "--res", "64", "--front", "0.3",
                                 "--rear", "0.3", "-q", *map(str, extra)])
    assert r.exit_code == 0, r.output
    return out


def _png(folder, name="normal.png"):
    return (read_image(str(folder / name))[0] * 65535).round().astype(np.int64)


@pytest.mark.parametrize("axes", ["yup_cm", "zup_m"])
def test_the_box_scene_from_fbx_bakes_as_from_obj(box_files, tmp_path, axes):
    """Normal and height maps of the FBX pair equal the OBJ pair's to the last 16-bit step; the
    report says which unit scale was applied."""
    ref = _bake(tmp_path, "obj", box_files / "high.ply", box_files / "low.obj", "--maps", "normal,height")
    got = _bake(tmp_path, "fbx", _fbx(f"box_high_{axes}.fbx"), _fbx(f"box_low_{axes}.fbx"), "--maps", "normal,height")
    assert np.abs(_png(got) - _png(ref)).max() <= 1
    h_ref, h_got = read_image(str(ref / "height.exr"))[0], read_image(str(got / "height.exr"))[0]
    assert np.abs(h_ref - h_got).max() < 1e-4
    read = json.loads((got / "report.json").read_text())["inputs"]["read"]
    scale = {"yup_cm": 0.01, "zup_m": 1.0}[axes]
    assert read["high"]["scale_to_metres"] == scale and read["low"]["scale_to_metres"] == scale
    assert read["low"]["up_axis"] == {"yup_cm": "+Y", "zup_m": "+Z"}[axes]


def test_parts_match_by_fbx_node_names(tmp_path):
    high, low = load_mesh(_fbx("two_parts_high.fbx")), load_mesh(_fbx("two_parts_low.fbx"))
    assert high.part_names == ("A_high", "B_high") and low.part_names == ("A_low", "B_low")
    out = _bake(tmp_path, "m", _fbx("two_parts_high.fbx"), _fbx("two_parts_low.fbx"))
    rep = json.loads((out / "report.json").read_text())
    assert rep["parts"]["pairs"] == [{"low": "A_low", "high": ["A_high"]}, {"low": "B_low", "high": ["B_high"]}]
    # the same meshes as OBJ (Blender's FBX holds the scene's normals to about 0.03 degrees: its
    # custom-normal storage), and the scene itself within that
    save_obj(tmp_path / "high.obj", high)
    save_obj(tmp_path / "low.obj", low)
    orig = join_parts(two_parts()[0])
    ka = np.lexsort(np.round(orig.vertices[orig.faces].reshape(-1, 3), 5).T)
    kb = np.lexsort(np.round(high.vertices[high.faces].reshape(-1, 3), 5).T)
    assert np.abs(orig.vertices[orig.faces].reshape(-1, 3)[ka] - high.vertices[high.faces].reshape(-1, 3)[kb]).max() < 1e-6
    dots = (orig.normals[orig.faces].reshape(-1, 3)[ka] * high.normals[high.faces].reshape(-1, 3)[kb]).sum(axis=1)
    assert np.degrees(np.arccos(np.clip(dots, -1, 1))).max() < 0.05
    ref = _bake(tmp_path, "o", tmp_path / "high.obj", tmp_path / "low.obj")
    assert np.abs(_png(out) - _png(ref)).max() <= 1


def test_a_cube_with_smoothing_groups_keeps_its_hard_edges():
    m = load_mesh(_fbx("box_low_smoothing_groups.fbx"))
    from bakery.mesh import face_normals

    fn, _ = face_normals(m.vertices, m.faces)
    corner = m.normals[m.faces]
    assert len(m.vertices) == 24  # every corner of a face its face's normal: split at every edge
    assert np.allclose(corner, fn[:, None, :], atol=1e-6)


def test_each_uv_set_bakes_with_uv_set(tmp_path, box_files):
    two = _fbx("box_low_two_uv_sets.fbx")
    first = load_mesh(two)
    second = load_mesh(two, uv_set="Lightmap")
    assert np.array_equal(load_mesh(two, uv_set=1).uv, second.uv) and not np.allclose(first.uv, second.uv)
    for i, m in enumerate((first, second)):
        save_obj(tmp_path / f"low{i}.obj", m)
    for i, flag in enumerate(("0", "Lightmap")):
        got = _bake(tmp_path, f"fbx{i}", box_files / "high.ply", two, "--uv-set", flag)
        ref = _bake(tmp_path, f"obj{i}", box_files / "high.ply", tmp_path / f"low{i}.obj")
        assert np.abs(_png(got) - _png(ref)).max() <= 1
        rep = json.loads((got / "report.json").read_text())
        assert rep["inputs"]["read"]["low"]["uv_set"] == ("UVMap" if i == 0 else "Lightmap")


@pytest.mark.parametrize("case, needle", [("not_fbx", "not an FBX"), ("no_meshes", "holds no meshes"),
                                          ("missing_texture", "bricks_not_here.png"), ("uv_set", "no UV set 'Nope'")])
def test_bad_fbx_input_fails_in_one_line(tmp_path, box_files, case, needle):
    if case == "not_fbx":
        low = tmp_path / "fake.fbx"
        low.write_text("; just a text file\nhello\n")
    else:
        low = _fbx({"no_meshes": "no_meshes.fbx", "missing_texture": "missing_texture.fbx",
                    "uv_set": "box_low_two_uv_sets.fbx"}[case])
    out = tmp_path / "out"
    extra = ["--uv-set", "Nope"] if case == "uv_set" else []
    r = CliRunner().invoke(cli, ["bake", str(box_files / "high.ply"), "--low", str(low), "-o", str(out), "--res", "32",
                                 "-q", *extra])
    assert r.exit_code == 1, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bakery: error:") and needle in lines[0], lines
    assert not out.exists()


def test_preview_and_lightmap_read_fbx(tmp_path):
    r = CliRunner().invoke(cli, ["preview", _fbx("box_low_zup_m.fbx"), "-o", str(tmp_path / "p.png"), "--size",
                                 "32x32", "-q"])
    assert r.exit_code == 0, r.output
    assert read_image(str(tmp_path / "p.png"))[0].max() > 0
    r = CliRunner().invoke(cli, ["lightmap", _fbx("two_parts_low.fbx"), "-o", str(tmp_path / "lm"), "--res", "16",
                                 "--samples", "4", "--sky", "1", "-q"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "lm" / "scene.glb").exists()


def test_ascii_fbx_units_negative_scale_and_names():
    """Two ASCII FBX 7.5 files of Assimp's tests (FBX SDK 2018): the same cubes (Cube2, Cube3),
    one file in metres (UnitScaleFactor 100, nodes scaled 0.1), one in centimetres (1, nodes
    scaled 10); in the first Cube1 mirrored (scale -1 on y); a non-ASCII node name: the same
    metres from both, and every triangle wound as its normals face."""
    from bakery.mesh import face_normals

    m = load_mesh(_fbx("cubes_with_mirroring_and_pivot.fbx"))
    cm = load_mesh(_fbx("cubes_with_names.fbx"))
    assert m.source["scale_to_metres"] == 1.0 and cm.source["scale_to_metres"] == 0.01
    assert cm.part_names == ("Cube2", "Куб1", "Cube3")
    assert m.n_faces == cm.n_faces == 420
    for p in (0, 2):  # Cube2, Cube3: the same corners, in metres
        a, b = (np.unique(np.round(x.vertices[x.faces[x.part == p]].reshape(-1, 3), 5), axis=0) for x in (m, cm))
        assert a.shape == b.shape and np.abs(a - b).max() < 2e-5
    for x in (m, cm):
        fn, _ = face_normals(x.vertices, x.faces)
        assert (np.einsum("ij,ij->i", fn, x.normals[x.faces].mean(axis=1)) > 0).all()


def test_instances_ngons_and_a_mirrored_instance():
    """A hexagonal prism (n-gon caps) and two linked duplicates, one mirrored: three parts of 20
    triangles, each in its place, wound as their normals face."""
    from bakery.mesh import face_normals

    m = load_mesh(_fbx("instances_ngons_mirrored.fbx"))
    assert m.part_names == ("prism", "prism_copy", "prism_mirrored")
    assert np.bincount(m.part).tolist() == [20, 20, 20]
    centres = [m.vertices[m.faces[m.part == p]].reshape(-1, 3).mean(axis=0)[0] for p in range(3)]
    assert np.allclose(centres, [0.0, 1.5, -1.5], atol=1e-6)
    fn, _ = face_normals(m.vertices, m.faces)
    assert (np.einsum("ij,ij->i", fn, m.normals[m.faces].mean(axis=1)) > 0).all()
