"""Named parts: reading them, matching low parts with high parts by name, and the matched bake
equal to baking each low part alone with its own high parts (the exploded bake)."""

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import angle_deg

from bakery.bake.parts import base_name, match_parts, matches
from bakery.config import BakeOptions, Match
from bakery.mesh import load_mesh, save_obj
from bakery.pipeline import bake_meshes
from bakery.scenes import join_parts, two_parts
from cli.main import cli

RES = 256


@pytest.mark.parametrize("low,high,expected", [
    ("Crate", "crate", True), ("crate_low", "Crate_High", True), ("CRATE_LO", "crate_hi", True),
    ("crate", "crate_high_bolts", True), ("crate_low", "crate_high.001", True),
    ("crate", "crate_lid", False), ("crate", "crates_high", False), ("crate_low", "crate_low", False),
    ("lid_low", "crate_high", False),
])
def test_names_match_as_bakers_match_them(low, high, expected):
    assert matches(base_name(low), high) is expected


def test_matching_reports_pairs_unmatched_and_unclaimed():
    highs, lows = two_parts()
    high = join_parts(highs | {"spare_high": highs["B_high"]})
    low = join_parts(lows | {"C_low": lows["B_low"]})
    m = match_parts(low, high, Match.AUTO)
    assert m.mode is Match.NAME and m.names == ("A_low", "B_low", "C_low")
    assert m.high_parts == (("A_high",), ("B_high",), ())
    assert m.unmatched == ["C_low"] and m.unclaimed == ("spare_high",)
    assert len(m.high_faces[2]) == high.n_faces  # unmatched: the whole high
    assert m.report()["pairs"][2] == {"low": "C_low", "high": "everything"}
    # a high part with no faces (a mesh built by hand) is nobody's match
    empty = dataclasses.replace(high, part_names=high.part_names + ("C_high",))
    assert match_parts(low, empty).high_parts[2] == ()
    # one named part on a side: no matching unless asked
    single = dataclasses.replace(low, part=np.zeros(low.n_faces, np.int64), part_names=("crate",))
    assert match_parts(single, high).mode is Match.OFF
    assert match_parts(single, high, Match.NAME).mode is Match.NAME


def _exploded(highs, lows, options):
    """Each low part baked alone with its own high part."""
    return {name: bake_meshes(highs[name + "_high"], lows[name + "_low"], options) for name in ("A", "B")}


@pytest.mark.parametrize("distances", ["given", "measured"])
@pytest.mark.parametrize("high_normals", [True, False], ids=["normals", "no-normals"])
def test_the_matched_bake_equals_the_exploded_bake(distances, high_normals):
    highs, lows = two_parts()
    if not high_normals:  # smooth normals computed by the bake, within each part
        highs = {k: dataclasses.replace(v, normals=None) for k, v in highs.items()}
    opts = BakeOptions(width=RES, height=RES, **(dict(front=(0.3, False), rear=(0.3, False))
                                                  if distances == "given" else {}))
    matched = bake_meshes(join_parts(highs), join_parts(lows), opts)
    assert matched.report["parts"]["match"] == "name"
    for name, alone in _exploded(highs, lows, opts).items():
        hit = alone.hit
        assert (matched.hit[hit]).all()
        assert angle_deg(matched.normal[hit], alone.normal[hit]).max() <= 0.01
        assert np.abs(matched.height[hit] - alone.height[hit]).max() <= 1e-6
        if distances == "measured":
            assert matched.report["settings"]["front_units"][name + "_low"] == alone.report["settings"]["front_units"]


def test_without_matching_the_hovering_part_takes_over():
    highs, lows = two_parts()
    opts = BakeOptions(width=RES, height=RES, front=(0.3, False), rear=(0.3, False), match=Match.OFF)
    merged = bake_meshes(join_parts(highs), join_parts(lows), opts)
    a = _exploded(highs, lows, opts)["A"]
    hit = a.hit
    wrong = angle_deg(merged.normal[hit], a.normal[hit]) > 1.0
    assert wrong.sum() > 300
    assert np.abs(merged.height[hit] - a.height[hit]).max() > 0.2  # B's top, not A's inset top


def test_an_unmatched_low_part_is_baked_against_everything_with_a_warning():
    highs, lows = two_parts()
    lows = {"A_low": lows["A_low"], "lid": lows["B_low"]}
    r = bake_meshes(join_parts(highs), join_parts(lows), BakeOptions(width=64, height=64, front=(0.3, False),
                                                                      rear=(0.3, False)))
    assert r.report["parts"]["unmatched_low"] == ["lid"]
    assert r.report["parts"]["unclaimed_high"] == ["B_high"]
    assert any("'lid'" in w for w in r.report["warnings"]) and any("'B_high'" in w for w in r.report["warnings"])


# -- reading parts ----------------------------------------------------------------------------

OBJ = """o Crate_low
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
f 1 2 3 4
g ignored_in_a_file_with_objects
o Lid_lo
v 0 0 1
v 1 0 1
v 1 1 1
f 5 6 7
o Crate_low
f 5 7 1
"""


def test_obj_objects_are_parts(tmp_path):
    (tmp_path / "a.obj").write_text(OBJ)
    m = load_mesh(tmp_path / "a.obj")
    assert m.part_names == ("Crate_low", "Lid_lo")
    assert m.part.tolist() == [0, 0, 1, 0]  # a quad (two triangles), then a triangle of each
    (tmp_path / "g.obj").write_text(OBJ.replace("o ", "g ").replace("g ignored_in_a_file_with_objects\n", ""))
    assert load_mesh(tmp_path / "g.obj").part_names == ("Crate_low", "Lid_lo")
    # the trimesh reader (negative indices are not a plain file) names them too
    (tmp_path / "t.obj").write_text(OBJ.replace("f 5 6 7", "f -4 -3 -2"))
    t = load_mesh(tmp_path / "t.obj")
    assert set(t.part_names) == {"Crate_low", "Lid_lo"} and t.part is not None
    # written back with an `o` per run of faces, read back the same
    save_obj(tmp_path / "b.obj", m)
    back = load_mesh(tmp_path / "b.obj")
    assert back.part_names == m.part_names and back.part.tolist() == m.part.tolist()


def test_unnamed_obj_has_no_parts(tmp_path):
    (tmp_path / "a.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n")
    m = load_mesh(tmp_path / "a.obj")
    assert m.part is None and m.part_names == ()


def test_gltf_nodes_are_parts_named_by_node_or_mesh(tmp_path):
    import trimesh

    scene = trimesh.Scene()
    box = trimesh.creation.box()
    scene.add_geometry(box, geom_name="crate_mesh", node_name="Crate_high")
    scene.add_geometry(box.copy(), geom_name="lid_mesh", node_name="Lid_high",
                       transform=trimesh.transformations.translation_matrix([0, 0, 2]))
    path = tmp_path / "s.glb"
    scene.export(path)
    m = load_mesh(path)
    assert m.part_names == ("Crate_high", "Lid_high") and np.bincount(m.part).tolist() == [12, 12]
    # a node without a name: its mesh's name
    from bakery.io.readers import read_gltf
    from bakery.mesh import _gltf_document

    doc, binary = _gltf_document(str(path))
    for node in doc["nodes"]:
        node.pop("name", None)
    parts = read_gltf(doc, binary)
    assert sorted(p["name"] for p, _ in parts) == ["crate_mesh", "lid_mesh"]


def test_cli_matches_named_obj_parts_by_default(tmp_path):
    highs, lows = two_parts()
    save_obj(tmp_path / "high.obj", join_parts(highs))
    save_obj(tmp_path / "low.obj", join_parts(lows))
    base = ["bake", tmp_path / "high.obj", "--low", tmp_path / "low.obj", "--res", 64, "--front", 0.3, "--rear", 0.3,
            "-q"]
    r = CliRunner().invoke(cli, [str(a) for a in base + ["-o", tmp_path / "m"]], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    rep = json.loads((tmp_path / "m" / "report.json").read_text())
    assert rep["parts"]["pairs"] == [{"low": "A_low", "high": ["A_high"]}, {"low": "B_low", "high": ["B_high"]}]
    r = CliRunner().invoke(cli, [str(a) for a in base + ["-o", tmp_path / "o", "--match", "off"]],
                           catch_exceptions=False)
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "o" / "report.json").read_text())["parts"] == {"match": "off"}
