"""Hard-surface bakes: rounded boxes over hard-edged box lows, smooth vs low ray normals, cages.

The truth is analytic: each texel's ray (from the low point along the interpolated smooth
normal) is intersected with the exact rounded box, whose normal there is known in closed form.
"""

import dataclasses

import numpy as np
import pytest
from conftest import angle_deg
from scipy.spatial import cKDTree

from bakery.bake.raysource import smooth_corner_normals
from bakery.bake.verify import decode_map, smooth_projection
from bakery.config import BakeOptions, RayNormals
from bakery.pipeline import bake_meshes
from bakery.scenes import RoundedBox, hard_cube, heightfield_high, unit_quad

RES = 192
BOXES = {"cube": ((1.0, 1.0, 1.0), 0.2), "brick": ((1.2, 0.6, 0.8), 0.15)}


@pytest.fixture(scope="module", params=list(BOXES))
def box_scene(request):
    half, radius = BOXES[request.param]
    box = RoundedBox(half, radius)
    high, low = box.mesh(24, 12), hard_cube(half)
    truth = smooth_projection(low, box, RES, RES)
    assert np.isfinite(truth.t).all()
    bakes = {rn: bake_meshes(high, low, BakeOptions(width=RES, height=RES, front=(0.1, False), rear=(0.3, False),
                                                      ray_normals=rn))
             for rn in RayNormals}
    return dict(box=box, high=high, low=low, frames=truth.frames, face=truth.frames.face, truth=truth.normal,
                bakes=bakes, depth=truth.t * np.einsum("ij,ij->i", truth.dirs, truth.frames.normal))


def test_smooth_rays_bake_the_analytic_smooth_projection(box_scene):
    r = box_scene["bakes"][RayNormals.SMOOTH]
    err = angle_deg(decode_map(box_scene["frames"], r.normal), box_scene["truth"])
    assert err.mean() < 0.02 and err.max() < 0.5, (err.mean(), err.max())
    assert r.report["counts"]["misses"] == 0
    assert r.report["rays"]["source"] == "smooth normals" and r.report["rays"]["split_corners"] == 36
    # the height is the hit's offset along the low's own (face) normal, not the ray's length
    h = r.height.reshape(-1)[box_scene["frames"].texel]
    assert np.abs(h - box_scene["depth"]).max() < 2e-3


def test_low_rays_wrap_each_face_around_the_bevel(box_scene):
    r = box_scene["bakes"][RayNormals.LOW]
    err = angle_deg(decode_map(box_scene["frames"], r.normal), box_scene["truth"])
    assert err.max() > 30 and err.mean() > 10 * angle_deg(
        decode_map(box_scene["frames"], box_scene["bakes"][RayNormals.SMOOTH].normal), box_scene["truth"]).mean()
    assert r.report["counts"]["misses"] > 0  # straight rays pass outside the rounded corners


def _seam_jumps(scene, world):
    """Angle between the world normals (n, 3) at each texel next to an edge of the low and at
    the nearest texel of the other face across that edge."""
    fr, low = scene["frames"], scene["low"]
    side = scene["face"] // 2  # two triangles per box face
    texel_size = 2 * np.max(np.abs(low.vertices)) / (RES / 3)
    jumps = []
    for f in range(6):
        mine, other = side == f, side != f
        d, j = cKDTree(fr.position[other]).query(fr.position[mine])
        near = d < 1.5 * texel_size  # texels of another face within a texel and a half: across an edge
        jumps.append(angle_deg(world[mine][near], world[other][j[near]]))
    return np.concatenate(jumps)


def test_no_seam_with_smooth_rays_and_a_seam_with_low_rays(box_scene):
    """Across every edge, the smooth bake changes as the true surface does; the low bake jumps."""
    truth = _seam_jumps(box_scene, box_scene["truth"])
    smooth = _seam_jumps(box_scene, decode_map(box_scene["frames"], box_scene["bakes"][RayNormals.SMOOTH].normal))
    low = _seam_jumps(box_scene, decode_map(box_scene["frames"], box_scene["bakes"][RayNormals.LOW].normal))
    assert truth.size > 100
    assert np.abs(smooth - truth).max() < 0.5, np.abs(smooth - truth).max()
    assert np.percentile(low - truth, 99) > 30.0, np.percentile(low - truth, 99)


def test_smooth_equals_low_on_a_low_with_smooth_normals():
    high, low = heightfield_high(64), unit_quad()
    a, b = (bake_meshes(high, low, BakeOptions(width=32, height=32, front=(0.1, False), rear=(0.1, False),
                                               ray_normals=rn)) for rn in RayNormals)
    assert np.array_equal(a.normal, b.normal) and np.array_equal(a.height, b.height)
    assert a.report["rays"]["split_corners"] == 0


def test_smooth_corner_normals_average_by_angle_and_keep_parts_apart():
    low = hard_cube()
    s = smooth_corner_normals(low)
    # every corner of a box is shared by three faces meeting at right angles
    assert np.allclose(np.abs(s), 1 / np.sqrt(3))
    assert np.allclose(np.sign(s), np.sign(low.vertices[low.faces]))
    # two parts touching at the same positions: no averaging across them
    part = np.repeat(np.arange(6), 2)
    own = smooth_corner_normals(low, part)
    assert np.allclose(own, low.normals[low.faces])


# -- cages ------------------------------------------------------------------------------------

def _pushed(low, d, normals=None):
    """The low with each vertex moved by d along `normals` (default: the box corners' averaged
    normal, (+-1, +-1, +-1) / sqrt(3) whatever the box's extents)."""
    n = np.sign(low.vertices) / np.sqrt(3) if normals is None else normals
    return dataclasses.replace(low, vertices=low.vertices + d * n, uv=None, normals=None, name="cage")


def test_a_pushed_out_cage_bakes_what_smooth_rays_bake(box_scene):
    high, low = box_scene["high"], box_scene["low"]
    d = 0.1
    smooth = box_scene["bakes"][RayNormals.SMOOTH]  # front 0.1, rear 0.3
    caged = bake_meshes(high, low, BakeOptions(width=RES, height=RES, rear=(0.3, False)), cage=_pushed(low, d))
    texels = box_scene["frames"].texel
    a = angle_deg(caged.normal.reshape(-1, 3)[texels], smooth.normal.reshape(-1, 3)[texels])
    assert a.mean() < 0.01 and a.max() < 0.01, (a.mean(), a.max())
    assert np.abs(caged.height - smooth.height).max() < 1e-6
    rep = caged.report
    assert rep["rays"]["source"] == "cage" and rep["settings"]["front_units"] == "cage"
    assert rep["counts"]["cage_open_vertices"] == 0 and rep["counts"]["cage_inward_samples"] == 0


def test_a_cage_split_at_hard_edges_is_reported_open():
    high, low = RoundedBox().mesh(16, 6), hard_cube()
    r = bake_meshes(high, low, BakeOptions(width=64, height=64, rear=(0.3, False)), cage=_pushed(low, 0.1, low.normals))
    assert r.report["counts"]["cage_open_vertices"] == 8  # every corner of the box
    assert any("cage is open" in w for w in r.report["warnings"])


def test_a_cage_overrides_front_and_ray_normals_with_warnings():
    high, low = RoundedBox().mesh(16, 6), hard_cube()
    r = bake_meshes(high, low, BakeOptions(width=32, height=32, front=(0.5, False), rear=(0.3, False),
                                           ray_normals=RayNormals.LOW), cage=_pushed(low, 0.1))
    assert any("--front ignored" in w for w in r.report["warnings"])
    assert any("--ray-normals ignored" in w for w in r.report["warnings"])
    assert r.report["rays"]["source"] == "cage"


def test_a_cage_inside_the_low_is_counted():
    high, low = RoundedBox().mesh(16, 6), hard_cube()
    r = bake_meshes(high, low, BakeOptions(width=64, height=64, rear=(0.3, False)), cage=_pushed(low, -0.05))
    assert r.report["counts"]["cage_inward_samples"] == r.report["counts"]["samples"]
    assert np.isfinite(r.normal).all()


def test_a_cage_must_follow_the_low():
    from bakery.errors import InputError

    high, low = RoundedBox().mesh(8, 4), hard_cube()
    cage = _pushed(low, 0.1)
    fewer = dataclasses.replace(cage, faces=cage.faces[:-1])
    with pytest.raises(InputError, match="cage cage has 11 triangles and the low hard-cube has 12"):
        bake_meshes(high, low, BakeOptions(width=32, height=32), cage=fewer)
    shuffled = dataclasses.replace(cage, faces=np.roll(cage.faces, 2, axis=0))
    with pytest.raises(InputError, match="does not follow the low's faces"):
        bake_meshes(high, low, BakeOptions(width=32, height=32), cage=shuffled)
    turned = dataclasses.replace(cage, faces=np.roll(cage.faces, 1, axis=1))  # corners in another order
    with pytest.raises(InputError, match="does not follow the low's faces"):
        bake_meshes(high, low, BakeOptions(width=32, height=32), cage=turned)


def _cli(*args):
    from click.testing import CliRunner

    from cli.main import cli

    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def test_cli_writes_the_cage_it_used_and_bakes_the_same_with_it(box_files, tmp_path):
    import json

    from bakery.io.imageio import read_image

    base = ["bake", box_files / "high.ply", "--low", box_files / "low.obj", "--res", 64, "--rear", 0.3, "-q"]
    r = _cli(*base, "--front", 0.1, "--write-cage", "-o", tmp_path / "a")
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["cage.obj", "height.exr", "normal.png", "report.json"]
    r = _cli(*base, "--cage", tmp_path / "a" / "cage.obj", "--write-cage", "-o", tmp_path / "b")
    assert r.exit_code == 0, r.output
    a, _ = read_image(tmp_path / "a" / "normal.png")
    b, _ = read_image(tmp_path / "b" / "normal.png")
    assert np.abs(a - b).max() <= 1 / 65535  # the same map, to the last 16-bit step
    rep = json.loads((tmp_path / "b" / "report.json").read_text())
    assert rep["rays"]["source"] == "cage" and rep["settings"]["cage"].endswith("cage.obj")
    # the cage written by a cage bake is that cage
    assert (tmp_path / "b" / "cage.obj").read_text() == (tmp_path / "a" / "cage.obj").read_text()


def test_cli_cage_errors(box_files, tmp_path):
    from bakery.mesh import save_obj

    small = dataclasses.replace(hard_cube(), faces=hard_cube().faces[:10])
    save_obj(tmp_path / "bad_cage.obj", small)
    r = _cli("bake", box_files / "high.ply", "--low", box_files / "low.obj", "--cage", tmp_path / "bad_cage.obj",
             "-o", tmp_path / "out", "--res", 32)
    assert r.exit_code == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "has 10 triangles" in lines[0] and "has 12" in lines[0], r.stderr
    assert not (tmp_path / "out").exists()
    r = _cli("bake", box_files / "high.ply", "--cage", tmp_path / "bad_cage.obj", "-o", tmp_path / "out2")
    assert r.exit_code == 2 and "--cage needs --low" in r.output
