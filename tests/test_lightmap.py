"""`bakery lightmap`: scenes' light maps with bounced light against closed forms (a furnace,
parallel plates, a point light, a sky, a sphere lit from its centre), leaks through a thin wall,
convergence, the outputs (scene.glb through the Khronos validator, the preview) and bad input."""

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from bakery.config import BakeOptions, LightmapOptions, MapKind
from bakery.io.imageio import read_image
from bakery.io.materials import Material
from bakery.lightmap.bake import _points, bake_lightmap
from bakery.lightmap.scene import Light, LightScene
from bakery.mesh import Mesh
from bakery.pipeline import bake_meshes
from bakery.scenes import sphere, uv_sphere
from bakery.scenes.rooms import cornell_box, furnace, parallel_plates, plate_form_factor, two_rooms, write_scene
from cli.main import cli


def _texel_points(result, res):
    """(texel, face, positions) of the bake's sample points."""
    m = result.mesh
    texel, face, bary, _, _, _ = _points(m, m.uv1[m.faces], res)
    return texel, face, np.einsum("nk,nkj->nj", bary, m.vertices[m.faces[face]])


@pytest.mark.parametrize("bounces, roulette, factor, gather", [(0, False, 1.0, False), (1, False, 1.5, False),
                                                                (3, True, 2.0, False), (1, False, 1.5, True),
                                                                (3, True, 2.0, True)])
def test_furnace_irradiance_is_pi_l_over_one_minus_rho(bounces, roulette, factor, gather):
    """rho 0.5, L 1 on every face of a closed box: E = pi L (no bounce), pi L (1 + rho) (one),
    pi L / (1 - rho) (all): within 1 % on average and 3 % at every texel, default samples; path
    tracing, and final gathering from a first pass."""
    r = bake_lightmap(furnace(albedo=0.5, radiance=1.0, n=2), LightmapOptions(res=32, bounces=bounces,
                                                                              roulette=roulette, gather=gather))
    E = r.E[r.coverage] / (np.pi * factor)
    assert r.coverage.sum() > 400 and np.isfinite(E).all()
    assert abs(E.mean() - 1) < 0.01, E.mean()
    assert np.abs(E - 1).max() < 0.03, np.abs(E - 1).max()
    assert np.allclose(E[:, 0], E[:, 1]) and np.allclose(E[:, 0], E[:, 2])


def _receiver_texels(r, res, gap, side=1.0):
    """The plates' bake r: (its E, the exact pi F (plate_form_factor over `side`) averaged over
    each texel's points) at the receiver's texels whose points are all on the receiver."""
    texel, face, P = _texel_points(r, res)
    recv = r.mesh.material[face] == 0
    whole = np.bincount(texel[recv], minlength=res * res) == np.bincount(texel, minlength=res * res)
    n = np.bincount(texel[recv], minlength=res * res)
    exact = np.bincount(texel[recv], weights=np.pi * plate_form_factor(P[recv, 0], P[recv, 1], gap, side),
                        minlength=res * res)
    sel = whole & (n > 0)
    return r.E.reshape(-1, 3)[sel, 0], exact[sel] / n[sel]


@pytest.mark.parametrize("n, gap", [(8, 0.1), (16, 0.1), (16, 0.3)])
def test_an_emitter_of_many_small_triangles_lights_every_texel_within_one_percent(n, gap):
    """The plates' emitter as an n x n grid of quads (128 or 512 triangles, each as near the
    receiver as it is big, or nearer): a texel's choice among them by their exact shares of its
    irradiance, and a point over each one's solid angle, keep every receiver texel within 1 % as
    with two triangles."""
    res = 32
    got, exact = _receiver_texels(bake_lightmap(parallel_plates(gap=gap, n=n), LightmapOptions(res=res)), res, gap)
    err = got / exact - 1
    assert len(got) > 150
    assert np.abs(err).max() < 0.01, np.abs(err).max()


@pytest.mark.parametrize("gap", [0.5, 0.15, 0.03])
def test_parallel_plates_every_texel_within_one_percent_of_the_form_factor(gap):
    """A unit-square emitter of radiance 1 over a black receiver: E = pi F(point, rectangle),
    averaged over each texel's points, within 1 % at every receiver texel. At a gap of 3 % of the
    side most of the emitter is seen at grazing angles: a shadow ray from the offset origin must
    stop short of the emitter's plane by the offset over the cosine there, not by the offset."""
    res = 32
    got, exact = _receiver_texels(bake_lightmap(parallel_plates(gap=gap), LightmapOptions(res=res)), res, gap)
    err = got / exact - 1
    assert len(got) > 150
    assert np.abs(err).max() < 0.01, np.abs(err).max()


@pytest.mark.parametrize("gap, n", [(0.15, 1), (0.5, 4)])
def test_an_emissive_texture_lights_by_its_texels(gap, n):
    """The plates' emitter with an emissive texture white on its half u < 1/2, black on the
    other (UV = the emitter's x, y): E = pi F(point, the white half) at every receiver texel
    within 2 % of the brightest, 0.5 % RMS (the emitter is sampled by its triangles' radiance,
    not by its texels: a sample finds black as often as white, the noise is higher than the
    plain plates'; 1.2 % worst, 0.34 % RMS at seeds 0 and 1, 0.26 % worst at 8x the samples);
    its triangles near the receiver (gap 0.15: sampled over their solid angle) and far (gap
    0.5, 4 x 4 quads: sampled by area)."""
    from bakery.io.materials import Texture

    res = 32
    scene = parallel_plates(gap=gap, n=n)
    img = np.zeros((4, 512, 4), np.float32)
    img[:, :256] = 1.0
    img[..., 3] = 1.0
    mats = list(scene.mesh.materials)
    mats[1] = dataclasses.replace(mats[1], textures={"emissive": Texture("half.png", _image=img)})
    mesh = dataclasses.replace(scene.mesh, uv=scene.mesh.vertices[:, :2].copy(), materials=tuple(mats))
    r = bake_lightmap(LightScene(mesh=mesh, lights=[], path="plates"), LightmapOptions(res=res))
    got, exact = _receiver_texels(r, res, gap, (0.5, 1.0))
    err = (got - exact) / exact.max()
    assert len(got) > 150 and exact.max() > 5 * exact.min()
    assert np.abs(err).max() < 0.02 and np.sqrt((err ** 2).mean()) < 0.005, (np.abs(err).max(), err)


def _plane(size=4.0, n=4):
    s = np.linspace(-size / 2, size / 2, n + 1)
    X, Z = np.meshgrid(s, s)
    V = np.stack([X.ravel(), np.zeros(X.size), Z.ravel()], 1)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    F = np.concatenate([np.stack([a, a + n + 1, a + 1], 1), np.stack([a + 1, a + n + 1, a + n + 2], 1)])
    N = np.tile([0.0, 1.0, 0.0], (len(V), 1))
    return Mesh(vertices=V, faces=F, normals=N, material=np.zeros(len(F), np.int64),
                materials=(Material(name="black", base_color=(0.0, 0.0, 0.0, 1.0)),))


def test_point_and_directional_lights_and_a_sky_over_a_black_plane():
    """A point light of intensity I at height h: E = I cos / s^2 (exact: one shadow ray per light);
    a directional light of 2 lux from 60 degrees: E = 2 cos 60; a uniform sky of radiance 0.5: pi 0.5."""
    res = 32
    plane = _plane()
    h, I = 1.5, 3.0
    scene = LightScene(mesh=plane, lights=[Light("point", (0.3, h, -0.2), (0, 0, -1), (1, 1, 1), I)], path="p")
    r = bake_lightmap(scene, LightmapOptions(res=res, samples=16))
    texel, _, P = _texel_points(r, res)
    n = np.bincount(texel, minlength=res * res)
    d = P - np.array([0.3, h, -0.2])
    exact = np.bincount(texel, weights=I * h / np.linalg.norm(d, axis=1) ** 3, minlength=res * res)
    got = r.E.reshape(-1, 3)[n > 0, 0]
    assert np.allclose(got, exact[n > 0] / n[n > 0], rtol=1e-4)
    d = np.array([0.0, -np.cos(np.pi / 3), np.sin(np.pi / 3)])
    scene = LightScene(mesh=plane, lights=[Light("directional", (0, 0, 0), tuple(d), (1, 1, 1), 2.0)], path="p")
    r = bake_lightmap(scene, LightmapOptions(res=res, samples=16))
    assert np.allclose(r.E[r.coverage], 2.0 * 0.5, rtol=1e-5)
    r = bake_lightmap(LightScene(mesh=plane, lights=[], path="p"), LightmapOptions(res=res, sky=(0.5, 0.5, 0.5)))
    assert abs(r.E[r.coverage].mean() / (np.pi * 0.5) - 1) < 0.005


def _cube(folder, suffix, faces):
    """A cube map's six faces (FACE_NAMES' order), each 8 x 8 of one colour."""
    from bakery.io.imageio import write_image
    from bakery.preview.envmap import FACE_NAMES

    os.makedirs(folder, exist_ok=True)
    for name, c in zip(FACE_NAMES, faces):
        img = np.tile(np.asarray(c, np.float32), (8, 8, 1))
        write_image(os.path.join(folder, name + suffix), img, **({"bits": "float"} if suffix == ".exr" else
                                                                 {"bits": 8, "linear": False}))
    return str(folder)


@pytest.mark.parametrize("tpu", [3.0, 16.0, 40.0])
def test_texels_per_unit_sizes_the_atlas_to_its_charts(tpu):
    """Without --res, the map is as large as the scene's charts at --texels-per-unit: every
    triangle at that density (sqrt(UV area x res^2 / area)) or a little above where xatlas rounds
    a small chart up to whole texels, and the map no larger than the charts plus padding need."""
    scene = cornell_box()
    r = bake_lightmap(scene, LightmapOptions(res=None, texels_per_unit=tpu, samples=4))
    m, res = r.mesh, r.E.shape[0]
    assert r.E.shape == (res, res, 3) and r.report["atlas"]["atlas_size"] == res
    uv, V = m.uv1[m.faces], m.vertices[m.faces]
    e1, e2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    a_uv = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) * res * res
    a3 = 0.5 * np.linalg.norm(np.cross(V[:, 1] - V[:, 0], V[:, 2] - V[:, 0]), axis=1)
    big = a3 > 1e-3 * a3.max()
    density = np.sqrt(a_uv[big] / a3[big])
    assert density.min() > 0.999 * tpu and density.max() < 1.3 * tpu 
    assert abs(np.sqrt(a_uv[big].sum() / a3[big].sum()) / tpu - 1) < 0.06  # the room's walls at tpu, the blocks above
    charts = a_uv.sum()
    assert charts <= res * res < 4 * charts + 50 * res * 4  # the charts, the gaps between them, padding
    assert np.isfinite(r.E).all() and r.coverage.sum() >= 0.5 * charts


def test_a_texel_density_beyond_the_largest_map_fails_in_one_line(tmp_path):
    path = write_scene(cornell_box(), str(tmp_path / "cornell.glb"))
    out = tmp_path / "out"
    run = CliRunner().invoke(cli, ["lightmap", path, "-o", str(out), "--texels-per-unit", "1e5", "--samples", "4", "-q"])
    assert run.exit_code == 1, run.output
    lines = run.output.strip().splitlines()
    assert len(lines) == 1 and "texels a side, more than 16,384" in lines[0], lines
    assert not out.exists()


def test_a_cube_map_sky_lights_by_the_solid_angle_of_each_face(tmp_path):
    """A black plane facing +y under a cube map whose +y face alone is bright: the directions of
    that face are those within the square of half-width 1 at distance 1, so E = pi L F with F the
    point-to-square form factor, 0.5541, wherever the texel is. An EXR face is linear radiance (here
    3, above what sRGB can hold); a PNG face is sRGB (0.5 is linear 0.2140)."""
    F = float(plate_form_factor(np.array([1.0]), np.array([1.0]), 1.0, 2.0)[0])  # the +y face from the centre
    assert abs(F - 0.554128) < 1e-5
    plane = LightScene(mesh=_plane(), lights=[], path="p")
    for suffix, value, linear in ((".exr", 3.0, 3.0), (".png", 0.5, 0.21404)):
        faces = [(0, 0, 0)] * 6
        faces[2] = (value, value, value)
        env = _cube(tmp_path / suffix[1:], suffix, faces)
        r = bake_lightmap(plane, LightmapOptions(res=16, samples=256, env=env))
        got = r.E[r.coverage]
        assert abs(got.mean() / (np.pi * linear * F) - 1) < 0.01, (suffix, got.mean(), np.pi * linear * F)
        assert np.isfinite(r.E).all()
    # the four side faces' upper halves and the top face are the whole hemisphere: E = pi L
    env = _cube(tmp_path / "upper", ".exr", [(2.0, 2.0, 2.0)] * 6)
    r = bake_lightmap(plane, LightmapOptions(res=16, samples=64, env=env))
    assert np.allclose(r.E[r.coverage], 2.0 * np.pi, rtol=1e-6)


def test_a_cube_map_with_a_missing_face_or_no_radiance_fails_in_one_line(tmp_path):
    scene = write_scene(LightScene(mesh=_plane(), lights=[], path="p"), str(tmp_path / "plane.glb"))
    env = _cube(tmp_path / "env", ".exr", [(1.0, 1.0, 1.0)] * 6)
    os.remove(os.path.join(env, "nz.exr"))
    _one_line_failure([scene, "--env", env], tmp_path, "has no nz image")
    env = _cube(tmp_path / "nan", ".exr", [(1.0, 1.0, 1.0)] * 6)
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(os.path.join(env, "px.exr"))
    px = buf.get_pixels(oiio.FLOAT)
    px[2, 3, 1] = np.nan
    px[5, 5, 0] = -1.0
    out = oiio.ImageBuf(oiio.ImageSpec(8, 8, 3, oiio.FLOAT))
    out.set_pixels(oiio.ROI(0, 8, 0, 8), px)
    assert out.write(os.path.join(env, "px.exr"))
    _one_line_failure([scene, "--env", env], tmp_path, "2 pixels are not a radiance")


@pytest.mark.parametrize("gather", [False, True])
def test_no_light_leaks_through_a_wall_one_percent_of_the_room_thick(gather):
    """Two rooms on one floor, split by a wall 0.02 thick (1 % of the room), a point light in one:
    the dark room's floor texels at the wall's foot (their texel is wider than the wall) under
    0.1 % of the lit room's; path tracing, and final gathering (whose first pass's floor texels
    under the wall hold the lit side)."""
    res = 32
    r = bake_lightmap(two_rooms(wall=0.02, size=2.0), LightmapOptions(res=res, samples=64, gather=gather))
    texel, face, P = _texel_points(r, res)
    m = r.mesh
    floor = m.part == m.part_names.index("floor")
    on = floor[face]
    n = np.bincount(texel[on], minlength=res * res)
    cx = np.bincount(texel[on], weights=P[on, 0], minlength=res * res) / np.maximum(n, 1)
    xs = P[on, 0]
    order = np.argsort(texel[on], kind="stable")
    t_sorted = texel[on][order]
    starts = np.flatnonzero(np.r_[True, t_sorted[1:] != t_sorted[:-1]])
    width = np.maximum.reduceat(xs[order], starts) - np.minimum.reduceat(xs[order], starts)
    assert width.max() > 0.02 * 3  # the floor's texels are wider than the wall
    E = r.E.reshape(-1, 3)[:, 0]
    foot = (n > 0) & (np.abs(cx) < 0.3)
    dark, lit = foot & (cx > 0.011), foot & (cx < -0.011)
    assert dark.sum() >= 4 and lit.sum() >= 4
    assert E[dark].max() < 1e-3 * E[lit].mean(), (E[dark].max(), E[lit].mean())


def test_final_gathering_agrees_with_path_tracing_and_is_less_noisy_for_its_time():
    """The Cornell box, 4 bounces: final gathering's converged map matches path tracing's (the
    same mean within 0.5 %, per texel within the two bakes' noise), and for the same rays cast its
    error against path tracing's converged map is smaller (RMS^2 x rays, the cost of an accuracy
    counted in rays, not seconds)."""
    scene = cornell_box()
    opts = dict(res=48, bounces=4, roulette=False)
    ref = bake_lightmap(scene, LightmapOptions(samples=1024, seed=7, **opts))
    cov = ref.hit
    g_ref = bake_lightmap(scene, LightmapOptions(samples=1024, seed=8, gather=True, **opts))
    mean = ref.E[cov].mean()
    assert abs(g_ref.E[cov].mean() / mean - 1) < 0.005
    rms, cost = {}, {}
    for gather in (False, True):
        r = bake_lightmap(scene, LightmapOptions(samples=64, gather=gather, **opts))
        rms[gather] = np.sqrt(((r.E - ref.E)[cov] ** 2).mean()) / mean
        cost[gather] = rms[gather] ** 2 * r.report["counts"]["rays"]
    assert np.sqrt(((g_ref.E - ref.E)[cov] ** 2).mean()) / mean < 0.5 * rms[False]
    assert cost[True] < 0.7 * cost[False], (rms, cost)
    assert g_ref.report["settings"]["gather"] and np.isfinite(g_ref.E).all()


def test_rms_falls_as_one_over_root_samples():
    """On the Cornell box: RMS against a bake of 16x the samples, at 16 and 64 samples (4x):
    about halved (1/sqrt(samples); the first bounce's low-discrepancy numbers do a little better)."""
    scene = cornell_box()
    ref = bake_lightmap(scene, LightmapOptions(res=24, samples=1024, seed=7)).E
    cov = bake_lightmap(scene, LightmapOptions(res=24, samples=1)).hit
    rms = {}
    for s in (16, 64):
        E = bake_lightmap(scene, LightmapOptions(res=24, samples=s)).E
        rms[s] = np.sqrt(((E - ref)[cov] ** 2).mean()) / ref[cov].mean()
    assert 1.6 < rms[16] / rms[64] < 3.0, rms


def test_a_bake_is_deterministic_and_the_seed_changes_it():
    scene = cornell_box()
    a, b = (bake_lightmap(scene, LightmapOptions(res=16, samples=8)).E for _ in range(2))
    c = bake_lightmap(scene, LightmapOptions(res=16, samples=8, seed=1)).E
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_a_bake_is_the_same_on_one_thread_as_on_all():
    """The threads take the tasks as they finish them (which thread traces which changes from
    run to run): the map is the same bytes however they fall, on one thread too."""
    import numba

    scene = cornell_box()
    opts = LightmapOptions(res=32, samples=16)
    a = bake_lightmap(scene, opts)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        b = bake_lightmap(scene, opts)
    finally:
        numba.set_num_threads(threads)
    assert a.report["counts"]["paths"] > 4 * 256  # several tasks
    assert np.array_equal(a.E, b.E)


def test_rays_in_packets_give_the_map_rays_one_at_a_time_give(monkeypatch):
    """The tracer's rays go to Embree 16 or 8 at a time where the processor traces packets
    natively, else one at a time: the same map (Embree's packet and single-ray kernels find the
    same hits), on the Cornell box with a point light and a spot besides its emitter."""
    from bakery.bake import rays

    lights = [Light("point", (0.3, 0.8, 0.4), (0, 0, -1), (1.0, 0.9, 0.8), 0.2),
              Light("spot", (0.6, 0.9, 0.5), (0, -1, 0), (1, 1, 1), 0.5, 0.3, 0.6)]
    scene = dataclasses.replace(cornell_box(), lights=lights)
    opts = LightmapOptions(res=32, samples=16)
    a = bake_lightmap(scene, opts)
    real = rays._lanes
    monkeypatch.setattr(rays, "_lanes", lambda lib, scene: min(real(lib, scene), 8))
    eight = bake_lightmap(scene, opts)
    monkeypatch.setattr(rays, "_lanes", lambda lib, scene: 0)
    b = bake_lightmap(scene, opts)
    for other in (eight, b):
        assert a.report["counts"] == other.report["counts"]
        assert abs(a.E.mean() / other.E.mean() - 1) < 1e-4
        differ = ~np.isclose(a.E, other.E, rtol=1e-6, atol=1e-9).all(axis=2)
        assert differ[a.coverage].mean() < 0.01


def test_bake_light_with_bounces_inside_a_sphere_lit_from_its_centre():
    """`bakery bake --maps light --bounces`: inside a sphere of albedo 0.8 lit by a point light at
    its centre every point sees the same: E = (I / R^2) / (1 - 0.8) = 5 I / R^2 (direct: I / R^2)."""
    def inward(m):
        return dataclasses.replace(m, faces=m.faces[:, ::-1].copy(), normals=-m.normals, tangents=None)

    high, low = inward(sphere(1.0, 24)), inward(uv_sphere(24, 12))
    for bounces, expect in ((0, 1.0), (2, 5.0)):
        r = bake_meshes(high, low, BakeOptions(width=32, height=32, maps=frozenset({MapKind.LIGHT}),
                                               front=(0.02, False), rear=(0.02, False), lights=((0, 0, 0, 1.0),),
                                               bounces=bounces, ao_rays=256))
        E = r.images["light"][r.hit]
        assert abs(E.mean() / expect - 1) < 0.02, (bounces, E.mean())
    assert r.report["settings"]["bounces"] == 2


def test_lightmap_command_writes_the_map_the_scene_and_the_report(tmp_path):
    scene = write_scene(cornell_box(), str(tmp_path / "cornell.glb"))
    out = tmp_path / "out"
    run = CliRunner().invoke(cli, ["lightmap", scene, "-o", str(out), "--res", "32", "--samples", "16", "-q"])
    assert run.exit_code == 0, run.output
    assert sorted(os.listdir(out)) == ["lightmap.exr", "report.json", "scene.glb"]
    rep = json.loads((out / "report.json").read_text())
    assert rep["settings"]["samples"] == 16 and rep["rays_per_second"] > 0 and rep["counts"]["rays"] > 0
    # the rate is the paths' rays over the tracing alone, the kernel's loading timed apart
    c, t = rep["counts"], rep["timings"]
    assert "kernels" in t and np.isclose(rep["rays_per_second"], (c["path_shadow_rays"] + c["path_bounce_rays"])
                                         / t["trace"])
    assert 0 < rep["noise"]["relative_std_error_mean"] < 1 and rep["atlas"]["source"] == "xatlas"
    E, _ = read_image(str(out / "lightmap.exr"))
    assert E.shape == (32, 32, 3) and np.isfinite(E).all() and E.max() > 0
    from tests.gltf_validator import validate

    for got in validate([out / "scene.glb"]):
        assert got["e"] == 0 and got["w"] == 0, got
    # scene.glb again, gathered: its TEXCOORD_1 is the atlas, the same texels, about the same light
    again = tmp_path / "again"
    run = CliRunner().invoke(cli, ["lightmap", str(out / "scene.glb"), "-o", str(again), "--res", "32", "--samples",
                                   "16", "--gather", "-q"])
    assert run.exit_code == 0, run.output
    rep2 = json.loads((again / "report.json").read_text())
    assert rep2["atlas"]["source"] == "TEXCOORD_1" and rep2["counts"]["texels"] == rep["counts"]["texels"]
    assert rep2["settings"]["gather"] and not rep["settings"]["gather"]
    E2, _ = read_image(str(again / "lightmap.exr"))
    assert np.isfinite(E2).all() and abs(E2.mean() / E.mean() - 1) < 0.1
    # the preview: base colour x E / pi, the red wall red
    png = tmp_path / "view.png"
    run = CliRunner().invoke(cli, ["preview", str(out / "scene.glb"), "--lightmap", str(out / "lightmap.exr"), "-o",
                                   str(png), "--eye", "0.5,0.5,2.2", "--target", "0.5,0.5,0", "--size", "64x64", "-q"])
    assert run.exit_code == 0, run.output
    img, _ = read_image(str(png))
    left = img[24:40, 2:8, :3].mean(axis=(0, 1))
    assert left[0] > 2 * left[1] and left[0] > 0.2
    # a second bake into the folder needs --overwrite
    run = CliRunner().invoke(cli, ["lightmap", scene, "-o", str(out), "--res", "32", "--samples", "16", "-q"])
    assert run.exit_code == 1 and "--overwrite" in run.output


def _one_line_failure(args, tmp_path, needle):
    out = tmp_path / "out"
    run = CliRunner().invoke(cli, ["lightmap", *args, "-o", str(out), "--res", "16", "--samples", "4", "-q"])
    assert run.exit_code == 1, run.output
    lines = run.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bakery: error:") and needle in lines[0], lines
    assert not out.exists()


def _with_lights(path, lights, nodes):
    """Rewrite the GLB at path with KHR_lights_punctual lights (their definitions) on extra
    nodes (glTF node dicts naming them), placed by the nodes' own transforms."""
    import struct

    data = open(path, "rb").read()
    jlen = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + jlen])
    rest = data[20 + jlen:]
    doc.setdefault("extensionsUsed", []).append("KHR_lights_punctual")
    doc.setdefault("extensions", {})["KHR_lights_punctual"] = {"lights": lights}
    first = len(doc["nodes"])
    doc["nodes"] += [dict(nd, extensions={"KHR_lights_punctual": {"light": i}}) for i, nd in enumerate(nodes)]
    doc["scenes"][doc.get("scene", 0)]["nodes"] += list(range(first, first + len(nodes)))
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    out = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + len(rest)) + struct.pack("<II", len(js), 0x4E4F534A)
    open(path, "wb").write(out + js + rest)


def test_punctual_lights_are_read_from_the_gltf_nodes_that_place_them(tmp_path):
    """KHR_lights_punctual in a GLB, each light placed by its node: a point light by its
    translation (E = I cos / s^2), a spot turned down by its node's rotation (shining along the
    node's -Z: straight down, E = I / h^2 under it, its cone angles read), a directional light by
    its node's matrix; `bakery lightmap` on the file bakes what they give."""
    from bakery.lightmap.scene import load_scene

    path = str(tmp_path / "lit.glb")
    write_scene(LightScene(mesh=_plane(), lights=[], path="p"), path)
    down = [-np.sin(np.pi / 4), 0.0, 0.0, np.cos(np.pi / 4)]  # -90 degrees about x: -Z to -Y
    _with_lights(path, [{"type": "point", "intensity": 3.0, "color": [1.0, 0.5, 0.25]},
                        {"type": "spot", "intensity": 5.0, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.6}},
                        {"type": "directional", "intensity": 2.0}],
                 [{"translation": [0.3, 1.5, -0.2]},
                  {"translation": [-1.0, 2.0, 1.0], "rotation": down},
                  {"matrix": [1, 0, 0, 0, 0, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1]}])  # -90 about x too
    scene = load_scene(path)
    kinds = [x.kind for x in scene.lights]
    assert kinds == ["point", "spot", "directional"]
    point, spot, sun = scene.lights
    assert np.allclose(point.position, (0.3, 1.5, -0.2)) and point.intensity == 3.0
    assert np.allclose(point.color, (1.0, 0.5, 0.25))
    assert np.allclose(spot.position, (-1.0, 2.0, 1.0)) and np.allclose(spot.direction, (0, -1, 0), atol=1e-12)
    assert (spot.inner, spot.outer) == (0.2, 0.6)
    assert np.allclose(sun.direction, (0, -1, 0), atol=1e-12)
    out = str(tmp_path / "out")
    got = CliRunner().invoke(cli, ["lightmap", path, "-o", out, "--res", "32", "--samples", "4", "--quiet"])
    assert got.exit_code == 0, got.output
    r = bake_lightmap(scene, LightmapOptions(res=32, samples=4))
    texel, _, P = _texel_points(r, 32)
    n = np.bincount(texel, minlength=32 * 32)
    d = P - np.array(point.position)
    s = np.linalg.norm(d, axis=1)
    exact = 3.0 * 1.5 / s ** 3 + 2.0  # the point light, red; the sun from straight above
    v = P - np.array(spot.position)
    cos_d = -v[:, 1] / np.linalg.norm(v, axis=1)  # the angle off the spot's axis
    c_o, c_i = np.cos(0.6), np.cos(0.2)
    k = np.clip((cos_d - c_o) / (c_i - c_o), 0, 1)
    exact = exact + 5.0 * k * k * 2.0 / np.linalg.norm(v, axis=1) ** 3
    exact = np.bincount(texel, weights=exact, minlength=32 * 32)
    ok = n > 0
    assert np.allclose(r.E.reshape(-1, 3)[ok, 0], exact[ok] / n[ok], rtol=1e-4)
    E, _ = read_image(os.path.join(out, "lightmap.exr"))
    assert np.allclose(E[..., 0], r.E[..., 0], rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("light, needle", [({"type": "point", "intensity": float("nan")}, "light 0's intensity is nan"),
                                           ({"type": "spot", "spot": {"outerConeAngle": float("inf")}},
                                            "light 0's outerConeAngle is inf"),
                                           ({"type": "point", "color": [1, "red", 1]}, "light 0's color"),
                                           ({"type": "area"}, "light 0 is of type 'area'")])
def test_a_light_the_scene_cannot_hold_fails_in_one_line_naming_the_file(tmp_path, light, needle):
    path = str(tmp_path / "bad.glb")
    write_scene(LightScene(mesh=_plane(), lights=[], path="p"), path)
    _with_lights(path, [light], [{"translation": [0.0, 1.0, 0.0]}])
    _one_line_failure([path], tmp_path, f"scene {path}: {needle}")


def test_a_scene_nothing_lights_fails_in_one_line(tmp_path):
    scene = LightScene(mesh=_plane(), lights=[], path="p")
    _one_line_failure([write_scene(scene, str(tmp_path / "dark.glb"))], tmp_path, "no light, no emitter and no sky")


def test_overlapping_texcoord_1_fails_unless_allowed(tmp_path):
    from bakery.lightmap.files import save_scene_glb

    m = _plane(n=1)  # two triangles, each on its own corners, both on one UV triangle
    m = dataclasses.replace(m, vertices=m.vertices[m.faces].reshape(-1, 3), normals=m.normals[m.faces].reshape(-1, 3),
                            faces=np.arange(6).reshape(2, 3), uv1=np.tile([[0.1, 0.1], [0.9, 0.1], [0.9, 0.9]], (2, 1)))
    path = str(tmp_path / "overlap.glb")
    save_scene_glb(path, m, [Light("point", (0, 1, 0), (0, 0, -1), (1, 1, 1), 1.0)])
    _one_line_failure([path], tmp_path, "overlap")
    run = CliRunner().invoke(cli, ["lightmap", path, "-o", str(tmp_path / "ok"), "--res", "16", "--samples", "4", "-q",
                                   "--allow-overlap"])
    assert run.exit_code == 0, run.output


def test_a_missing_texture_fails_in_one_line(tmp_path):
    (tmp_path / "room.obj").write_text("mtllib room.mtl\nv 0 0 0\nv 1 0 0\nv 1 0 1\nvt 0 0\nvt 1 0\nvt 1 1\n"
                                       "vn 0 1 0\nusemtl wall\nf 1/1/1 3/3/1 2/2/1\n")
    (tmp_path / "room.mtl").write_text("newmtl wall\nKd 0.5 0.5 0.5\nmap_Kd bricks.png\n")
    _one_line_failure([str(tmp_path / "room.obj"), "--sky", "1"], tmp_path, "bricks.png")


def test_denoise_lowers_the_error_and_keeps_charts_apart(tmp_path):
    """At 48^2 the Cornell box's charts are a few texels across, the least a denoiser has to work
    with: it takes a fifth to a quarter off the RMS of a 16-sample bake (0.70-0.80 over seeds 0-3,
    against 2,048 samples); docs/scene-light-maps.md has its gain at 256^2."""
    pytest.importorskip("pyoidn")
    from bakery.lightmap.denoise import charts

    scene = cornell_box()
    ref = bake_lightmap(scene, LightmapOptions(res=48, samples=2048)).E
    noisy = bake_lightmap(scene, LightmapOptions(res=48, samples=16))
    clean = bake_lightmap(scene, LightmapOptions(res=48, samples=16, denoise=True))
    cov = noisy.hit
    rms = [np.sqrt(((x - ref)[cov] ** 2).mean()) for x in (noisy.E, clean.E)]
    assert rms[1] < 0.85 * rms[0], rms
    assert np.isfinite(clean.E).all() and clean.E.min() >= 0
    # chart by chart: a chart's texels come out the same when another chart's light changes
    labels, n = charts(noisy.coverage)
    assert n >= 5
    from bakery.lightmap.denoise import denoise

    E = noisy.E.copy()
    base = denoise(E, noisy.albedo, noisy.normal, noisy.coverage, padding=0)
    E2 = E.copy()
    E2[labels == 1] *= 50.0
    other = denoise(E2, noisy.albedo, noisy.normal, noisy.coverage, padding=0)
    keep = (labels > 1)
    assert np.allclose(base[keep], other[keep])


def test_a_batch_bakes_a_light_map_scene_beside_a_bake(tmp_path):
    """A manifest's asset with `scene` is `bakery lightmap SCENE`: baked, then up to date."""
    from bakery.scenes import write_plane_scene

    (tmp_path / "plane").mkdir()
    write_plane_scene(tmp_path / "plane", 16)
    write_scene(cornell_box(), str(tmp_path / "cornell.glb"))
    manifest = tmp_path / "m.toml"
    manifest.write_text('[defaults]\nres = 32\nmaps = "normal"\n\n[[asset]]\nname = "plane"\n'
                        'high = "plane/high.ply"\nlow = "plane/low.obj"\n\n[[asset]]\nname = "room"\n'
                        'scene = "cornell.glb"\nres = 16\nsamples = 8\nbounces = 2\n')
    exe = [sys.executable, "-m", "cli"]
    for status in ("baked", "up to date"):
        r = subprocess.run(exe + ["batch", str(manifest), "-q"], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        summary = json.loads((tmp_path / "m.batch.json").read_text())
        assert [a["status"] for a in summary["assets"]] == [status, status], summary
    rep = json.loads((tmp_path / "out" / "room" / "report.json").read_text())
    assert rep["settings"]["samples"] == 8 and rep["settings"]["bounces"] == 2
    assert (tmp_path / "out" / "room" / "lightmap.exr").exists()
