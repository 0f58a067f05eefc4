"""Object-space normal maps, and the maps that show a bake's own failures: misses.png,
distance.exr and the marks on the compare sheet."""

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import angle_deg

from bakery.config import BakeOptions, MapKind, RayNormals
from bakery.conventions import texel_centers_uv
from bakery.io.imageio import read_image
from bakery.mesh import save_obj, save_ply
from bakery.pipeline import bake_files, bake_meshes
from bakery.scenes import HeightField, RoundedBox, hard_cube, heightfield_high, unit_quad
from cli.main import cli

GREY, RED, BLUE = (0.5, 0.5, 0.5), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)


def _opts(**kw):
    return BakeOptions(**({"width": 64, "height": 64, "front": (0.1, False), "rear": (0.3, False)} | kw))


def test_object_normal_map_holds_the_high_normal_in_mesh_coordinates(tmp_path):
    high, low = heightfield_high(128), unit_quad()
    # turn the scene: object space is the mesh's, whatever the low's tangent frame
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    turn = lambda m: dataclasses.replace(m, vertices=m.vertices @ rot.T, normals=m.normals @ rot.T)  # noqa: E731
    r = bake_meshes(turn(high), turn(low), _opts(maps=frozenset({MapKind.OBJECT_NORMAL})))
    assert "tangents" not in r.report["timings"]  # no tangent frames needed
    u, v = texel_centers_uv(64, 64)
    U, V = np.meshgrid(u, v)
    truth = HeightField().normal(U, V) @ rot.T
    assert angle_deg(r.images["object_normal"], truth).max() < 0.05
    # filed as 0.5 n + 0.5, whatever the green convention
    save_ply(tmp_path / "high.ply", turn(high))
    save_obj(tmp_path / "low.obj", turn(low))
    for conv in ("gl", "dx"):
        out = tmp_path / conv
        res = CliRunner().invoke(cli, ["bake", str(tmp_path / "high.ply"), "--low", str(tmp_path / "low.obj"), "-o",
                                       str(out), "--res", "64", "--front", "0.1", "--rear", "0.1", "--maps",
                                       "object_normal", "--convention", conv, "-q"], catch_exceptions=False)
        assert res.exit_code == 0, res.output
        img, attrs = read_image(out / "object_normal.png")
        assert attrs["bakery:kind"] == "object-space normal"
        assert angle_deg(img * 2 - 1, truth).max() < 0.1


@pytest.fixture(scope="module")
def box():
    return RoundedBox().mesh(24, 8), hard_cube()


def test_misses_map_shows_where_rays_found_nothing(box):
    from bakery.bake.maps import miss_colors

    high, low = box
    r = bake_meshes(high, low, _opts(maps=frozenset({MapKind.MISSES, MapKind.NORMAL}), ray_normals=RayNormals.LOW))
    colors = miss_colors(r.images["misses"])
    red = np.all(np.isclose(colors, RED), axis=2)
    grey = np.all(np.isclose(colors, GREY), axis=2)
    black = np.all(colors == 0, axis=2)
    assert red.sum() == r.report["counts"]["miss_texels"] > 0  # straight rays pass outside the rounded corners
    assert (red | grey).sum() == r.report["counts"]["texels"]
    assert np.array_equal(black, ~r.coverage)
    # with smooth rays nothing is missed
    s = bake_meshes(high, low, _opts(maps=frozenset({MapKind.MISSES})))
    assert s.report["counts"]["miss_texels"] == 0 and np.all(s.images["misses"][s.coverage, 1] == 0)


def test_misses_map_shows_back_face_hits_in_blue_and_fractions_with_supersampling(box):
    from bakery.bake.maps import miss_colors

    high, low = box
    inside_out = dataclasses.replace(high, normals=-high.normals)  # every hit's normal faces away
    r = bake_meshes(inside_out, low, _opts(maps=frozenset({MapKind.MISSES})))
    colors = miss_colors(r.images["misses"])
    assert np.all(np.isclose(colors[r.coverage], BLUE))
    k = bake_meshes(high, low, _opts(maps=frozenset({MapKind.MISSES}), supersample=2, ray_normals=RayNormals.LOW))
    frac = k.images["misses"][k.coverage, 1]
    assert np.all(np.isin(np.round(frac * 4), [0, 1, 2, 3, 4])) and (frac > 0).any() and (frac < 1).any()
    partly = (frac > 0) & (frac < 1)
    assert partly.any()  # texels at the edge of a miss region: part red, part grey


def test_distance_map_is_the_ray_length_and_height_its_part_along_the_normal(box):
    high, low = box
    maps = frozenset({MapKind.DISTANCE, MapKind.HEIGHT})
    straight = bake_meshes(high, low, _opts(maps=maps, ray_normals=RayNormals.LOW))
    hit = straight.hit
    assert np.array_equal(straight.images["distance"][hit], straight.height[hit])
    assert np.all(straight.images["distance"][~straight.hit] == 0)  # not padded: misses stay 0
    smooth = bake_meshes(high, low, _opts(maps=maps))
    d, h = smooth.images["distance"][smooth.hit], smooth.height[smooth.hit]
    assert np.all(d <= 1e-9) and np.all(np.abs(h) <= np.abs(d) + 1e-9)  # inward; the rays are tilted
    assert (np.abs(h) < np.abs(d) - 1e-3).any()


def test_diagnostic_maps_are_filed_and_not_mipped(box, tmp_path):
    high, low = box
    save_ply(tmp_path / "high.ply", high)
    save_obj(tmp_path / "low.obj", low)
    out = tmp_path / "o"
    report = bake_files(str(tmp_path / "high.ply"), str(tmp_path / "low.obj"), str(out),
                        _opts(maps=frozenset({MapKind.MISSES, MapKind.DISTANCE, MapKind.OBJECT_NORMAL}), mips=True,
                              ray_normals=RayNormals.LOW))
    names = sorted(p.name for p in out.iterdir())
    assert "misses.png" in names and "distance.exr" in names and "object_normal_mip1.png" in names
    assert not any(n.startswith(("misses_mip", "distance_mip")) for n in names)
    img, attrs = read_image(out / "misses.png")
    assert img.shape == (64, 64, 3) and "red: no hit" in attrs["bakery:legend"]
    dist, attrs = read_image(out / "distance.exr")
    assert dist.shape == (64, 64, 1) and np.isfinite(dist).all()
    assert set(report["outputs"]) >= {"misses", "distance", "object_normal"}


def test_compare_sheet_marks_texels_filled_for_want_of_a_hit(box, tmp_path):
    high, low = box
    save_ply(tmp_path / "high.ply", high)
    save_obj(tmp_path / "low.obj", low)
    stats = {}
    for rn in ("low", "smooth"):
        out = tmp_path / rn
        res = CliRunner().invoke(cli, ["bake", str(tmp_path / "high.ply"), "--low", str(tmp_path / "low.obj"), "-o",
                                       str(out), "--res", "64", "--front", "0.1", "--rear", "0.3", "--ray-normals", rn,
                                       "--preview", "-q"], catch_exceptions=False)
        assert res.exit_code == 0, res.output
        stats[rn] = json.loads((out / "preview.json").read_text())
        sheet, _ = read_image(out / "preview.png")
        magenta = (sheet[..., 0] > 0.95) & (sheet[..., 1] < 0.05) & (sheet[..., 2] > 0.95)
        assert (magenta.sum() > 0) == (rn == "low")
    assert stats["low"]["miss_pixels"] > 0 and stats["smooth"]["miss_pixels"] == 0
