"""Ambient occlusion baked by ray casting, against the closed-form answer of a trench: a floor
between two long walls of height h has, at distance y from one wall of a trench of width 1, the
cosine-weighted open fraction ((1 - y) / sqrt((1 - y)^2 + h^2) + y / sqrt(y^2 + h^2)) / 2."""

import dataclasses

import numpy as np
import pytest
from click.testing import CliRunner

from bakery.config import BakeOptions, MapKind
from bakery.conventions import texel_centers_uv
from bakery.io.imageio import read_image
from bakery.mesh import save_obj, save_ply
from bakery.pipeline import bake_meshes
from bakery.scenes import Trench
from cli.main import cli

RES = 64


def _ao(trench, rays, res=RES, **kw):
    opts = BakeOptions(width=res, height=res, maps=frozenset({MapKind.AO}), front=(0.01, False), rear=(0.01, False),
                       ao_rays=rays, ao_distance=(1000.0, False), **kw)
    return bake_meshes(trench.high(), trench.low(), opts)


@pytest.mark.parametrize("h", [0.6, 1.5])
def test_ao_matches_the_trench_closed_form_and_converges(h):
    trench = Trench(h)
    _, v = texel_centers_uv(RES, RES)
    truth = trench.ao(v)[:, None]
    rms = {}
    for rays in (16, 64, 256):
        r = _ao(trench, rays)
        err = r.images["ao"] - truth
        assert abs(err.mean()) < 0.005, (rays, err.mean())  # no bias
        rms[rays] = float(np.sqrt((err ** 2).mean()))
        assert "tangents" not in r.report["timings"]  # an AO-only bake needs no tangent frames
        assert r.report["counts"]["ao_rays"] == rays * RES * RES
    assert rms[16] <= 0.078 and rms[64] <= 0.024, rms  # Blender's at the same counts
    assert rms[256] < rms[64] < rms[16]


def test_ao_is_deterministic_and_the_same_at_any_scale():
    trench = Trench(1.0)
    a, b = _ao(trench, 32), _ao(trench, 32)
    assert np.array_equal(a.images["ao"], b.images["ao"])
    for scale in (1e-4, 1e4):
        moved = Trench(1.0)
        big = bake_meshes(dataclasses.replace(moved.high(), vertices=moved.high().vertices * scale),
                          dataclasses.replace(moved.low(), vertices=moved.low().vertices * scale),
                          BakeOptions(width=RES, height=RES, maps=frozenset({MapKind.AO}), front=(0.01 * scale, False),
                                      rear=(0.01 * scale, False), ao_rays=32, ao_distance=(1000.0 * scale, False)))
        assert np.abs(big.images["ao"] - a.images["ao"]).mean() < 0.002
    other_seed = _ao(trench, 32, seed=1)
    assert not np.array_equal(other_seed.images["ao"], a.images["ao"])


def test_the_low_occludes_when_asked():
    trench = Trench(1.0)
    lid = dataclasses.replace(trench.low(), vertices=trench.low().vertices + [0.0, 0.0, 0.2])
    opts = dict(width=32, height=32, maps=frozenset({MapKind.AO}), front=(0.01, False), rear=(0.3, False),
                ao_distance=(1000.0, False))
    open_ = bake_meshes(trench.high(), lid, BakeOptions(**opts))
    shut = bake_meshes(trench.high(), lid, BakeOptions(**opts, ao_include_low=True))
    assert shut.images["ao"].mean() < open_.images["ao"].mean() - 0.3


def test_ao_files_supersampling_and_mips(tmp_path):
    trench = Trench(1.0)
    save_ply(tmp_path / "high.ply", trench.high())
    save_obj(tmp_path / "low.obj", trench.low())
    base = ["bake", tmp_path / "high.ply", "--low", tmp_path / "low.obj", "--res", 32, "--front", 0.01, "--rear", 0.01,
            "--maps", "ao", "--ao-rays", 16, "--ao-distance", 1000, "-q"]
    # a texel's --ao-rays are divided between its supersamples: 64 for 2x2 is 16 a sample
    r = CliRunner().invoke(cli, [str(a) for a in base + ["-o", tmp_path / "png", "--supersample", 2, "--mips",
                                                         "--ao-rays", 64]], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    img, attrs = read_image(tmp_path / "png" / "ao.png")
    assert img.shape == (32, 32, 1) and attrs["bakery:kind"] == "ambient occlusion"
    assert (tmp_path / "png" / "ao_mip1.png").exists()
    _, v = texel_centers_uv(32, 32)
    assert np.abs(img[..., 0] - Trench(1.0).ao(v)[:, None]).mean() < 0.03
    r = CliRunner().invoke(cli, [str(a) for a in base + ["-o", tmp_path / "exr", "--format", "exr"]],
                           catch_exceptions=False)
    assert r.exit_code == 0, r.output
    assert (tmp_path / "exr" / "ao.exr").exists()


def test_light_map_is_the_analytic_irradiance_and_zero_in_the_shadow():
    from bakery.scenes import shadow_wall

    high, low = shadow_wall(0.3, 0.3)
    light, intensity = np.array([0.0, 0.5, 0.6]), 2.0
    r = bake_meshes(high, low, BakeOptions(width=RES, height=RES, maps=frozenset({MapKind.LIGHT}), front=(0.01, False),
                                           rear=(0.01, False), lights=((*light, intensity),)))
    E = r.images["light"]
    u, v = texel_centers_uv(RES, RES)
    U, V = np.meshgrid(u, v)
    to = light - np.stack([U, V, np.zeros_like(U)], axis=-1)
    s2 = (to ** 2).sum(axis=-1)
    truth = intensity * (to[..., 2] / np.sqrt(s2)) / s2  # I cos(theta) / s^2
    end = 0.3 * 0.6 / (0.6 - 0.3)  # where the wall's shadow ends
    near_edge = (np.abs(U - 0.3) < 2 / RES) | (np.abs(U - end) < 2 / RES)
    shadow = (U > 0.3) & (U < end) & ~near_edge
    lit = ~((U > 0.3) & (U < end)) & ~near_edge
    assert np.all(np.abs(E[lit] - truth[lit]) <= 0.005 * truth[lit])
    assert np.all(E[shadow] == 0)
    # a directional light straight down: E = I everywhere but right behind the wall... which it does not shadow
    d = bake_meshes(high, low, BakeOptions(width=16, height=16, maps=frozenset({MapKind.LIGHT}), front=(0.01, False),
                                           rear=(0.01, False), light_dirs=((0.0, 0.0, 1.0, 3.0),)))
    assert np.allclose(d.images["light"], 3.0)


def test_light_map_needs_a_light():
    from bakery.errors import OptionError

    with pytest.raises(OptionError, match="needs lights"):
        BakeOptions(maps=frozenset({MapKind.LIGHT}))


def test_thickness_is_the_mean_distance_inside_divided_by_the_distance():
    from bakery.scenes import Slab

    slab = Slab(0.2)
    r = bake_meshes(slab.high(), slab.low(), BakeOptions(width=8, height=8, maps=frozenset({MapKind.THICKNESS}),
                                                       front=(0.01, False), rear=(0.01, False), ao_rays=1024,
                                                       ao_distance=(1.0, False)))
    th = r.images["thickness"]
    # the truth: cosine-weighted rays from the top face into the box, each until it leaves the box
    _, v = texel_centers_uv(8, 8)
    rng = np.random.default_rng(0)
    u1, u2 = rng.random(200_000), rng.random(200_000)
    rad, phi = np.sqrt(u1), 2 * np.pi * u2
    d = np.stack([rad * np.cos(phi), rad * np.sin(phi), -np.sqrt(1 - u1)], axis=1)
    for i in (1, 4, 6):
        for j in (1, 3, 6):
            p = np.array([0.25 + 0.5 * (j + 0.5) / 8, 0.25 + 0.5 * (1 - (i + 0.5) / 8), 0.0])
            with np.errstate(divide="ignore"):
                t_exit = np.min(np.where(d > 0, (np.array([1.0, 1.0, 0.0]) - p) / d,
                                         np.where(d < 0, (np.array([0.0, 0.0, -0.2]) - p) / d, np.inf)), axis=1)
            assert abs(th[i, j] - np.minimum(t_exit, 1.0).mean()) < 0.01, (i, j, th[i, j])


def test_preview_shades_with_the_baked_ao_and_light_map(tmp_path):
    from bakery.bake.mips import srgb_to_linear
    from bakery.preview.camera import Camera
    from bakery.preview.render import Maps, RenderOptions, render
    from bakery.preview.shade import Material

    low = Trench(1.0).low()
    cam = Camera(eye=(0.0, 0.5, 3.0), target=(0.0, 0.5, 0.0), up=(0.0, 1.0, 0.0), fov=30)
    flat = Material(ambient=0.2, diffuse=0.8, specular=0.0)
    opts = RenderOptions(width=32, height=32, material=flat)
    ones = np.ones((16, 16))
    lit = render(low, cam, Maps(ao=ones), opts)
    dark = render(low, cam, Maps(ao=ones * 0.0), opts)
    inside = lit.mask
    assert (dark.image[inside] < lit.image[inside]).all()  # the ambient term is gone
    # a light map replaces the lights' diffuse term: linear colour = albedo (ambient + diffuse E)
    E = 0.5
    baked = render(low, cam, Maps(light=ones * E, ao=ones * 0.0), opts)
    albedo = srgb_to_linear(np.array(flat.albedo))
    assert np.allclose(srgb_to_linear(baked.image[inside]), albedo * flat.diffuse * E, atol=2e-3)
    # from the command line
    trench = Trench(1.0)
    save_obj(tmp_path / "low.obj", trench.low())
    save_ply(tmp_path / "high.ply", trench.high())
    r = CliRunner().invoke(cli, ["bake", str(tmp_path / "high.ply"), "--low", str(tmp_path / "low.obj"), "-o",
                                 str(tmp_path / "b"), "--res", "16", "--front", "0.01", "--rear", "0.01", "--maps",
                                 "ao,light", "--light", "0,0.5,2,4", "--ao-rays", "8", "-q"], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(cli, ["preview", str(tmp_path / "low.obj"), "--ao", str(tmp_path / "b" / "ao.png"),
                                 "--light-map", str(tmp_path / "b" / "light.exr"), "-o", str(tmp_path / "p.png"),
                                 "--size", "32x32", "-q"], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    assert (tmp_path / "p.png").exists()


def test_light_maps_with_matched_parts_and_a_cage():
    from bakery.scenes import RoundedBox, hard_cube, join_parts, two_parts

    highs, lows = two_parts()
    opts = dict(width=32, height=32, maps=frozenset({MapKind.AO, MapKind.THICKNESS, MapKind.LIGHT}),
                front=(0.3, False), rear=(0.3, False), ao_rays=16, lights=((0.0, 0.0, 3.0, 9.0),))
    matched = bake_meshes(join_parts(highs), join_parts(lows), BakeOptions(**opts))
    assert matched.report["parts"]["match"] == "name"
    for name in ("ao", "light", "thickness"):
        img = matched.images[name]
        assert np.isfinite(img).all() and img.min() >= 0
    # part B (the plate hovering over A) shadows A's top in AO: the whole high occludes
    alone = bake_meshes(highs["A_high"], lows["A_low"], BakeOptions(**opts))
    hit = alone.hit
    assert matched.images["ao"][hit].mean() < alone.images["ao"][hit].mean() - 0.01
    high, low = RoundedBox().mesh(16, 6), hard_cube()
    cage = dataclasses.replace(low, vertices=low.vertices + 0.1 * np.sign(low.vertices) / np.sqrt(3))
    caged = bake_meshes(high, low, BakeOptions(width=32, height=32, maps=frozenset({MapKind.AO}), rear=(0.3, False),
                                               ao_rays=16), cage=cage)
    free = caged.images["ao"][caged.coverage]
    # a convex box: nothing occludes, but for the odd ray of a coarse facet's smooth-normal lobe
    # that dips under the facet into its neighbour
    assert free.mean() > 0.995 and free.min() >= 0.9


def test_a_light_map_beyond_float32_is_one_error_and_no_files(tmp_path):
    from bakery.scenes import shadow_wall

    high, low = shadow_wall()
    save_ply(tmp_path / "high.ply", high)
    save_obj(tmp_path / "low.obj", low)
    # a light on the floor at a texel centre, far too bright: I / s^2 overflows float32 there
    r = CliRunner().invoke(cli, ["bake", str(tmp_path / "high.ply"), "--low", str(tmp_path / "low.obj"), "-o",
                                 str(tmp_path / "out"), "--res", "64", "--front", "0.01", "--rear", "0.01", "--maps",
                                 "normal,light", "--light", "0.5078125,0.5078125,0,1e38", "-q"], catch_exceptions=False)
    assert r.exit_code == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "NaN or Inf" in lines[0] and "light map" in lines[0], r.stderr
    assert not (tmp_path / "out").exists()  # not even the normal map
