"""Map kinds: height to normal, colour bakes, solid textures, bump, mips from the CLI, rebaking."""

import json
import os
import shutil

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import DATA, angle_deg

from bakery.bake.heightmap import Kernel, height_to_normal
from bakery.bake.mips import level_sizes
from bakery.config import BakeOptions, MapKind
from bakery.conventions import decode_normal, texel_centers_uv
from bakery.io.imageio import read_image, read_mip_levels, write_image
from bakery.mesh import load_mesh, save_obj
from bakery.pipeline import bake_files, bake_meshes
from bakery.scenes import heightfield_high, unit_quad, write_plane_scene
from bakery.scenes.procedural import solid_color
from cli.main import cli


def field(res):
    """h(u, v) = 0.02 sin(2 pi u) cos(2 pi v) + 0.01 sin(4 pi (u + v)) and its exact normal."""
    u, v = texel_centers_uv(res, res)
    U, V = np.meshgrid(u, v)
    h = 0.02 * np.sin(2 * np.pi * U) * np.cos(2 * np.pi * V) + 0.01 * np.sin(4 * np.pi * (U + V))
    gu = 0.04 * np.pi * np.cos(2 * np.pi * U) * np.cos(2 * np.pi * V) + 0.04 * np.pi * np.cos(4 * np.pi * (U + V))
    gv = -0.04 * np.pi * np.sin(2 * np.pi * U) * np.sin(2 * np.pi * V) + 0.04 * np.pi * np.cos(4 * np.pi * (U + V))
    n = np.stack([-gu, -gv, np.ones_like(gu)], axis=-1)
    return h, n / np.linalg.norm(n, axis=-1, keepdims=True)


@pytest.mark.parametrize("kernel", list(Kernel))
def test_height_to_normal_matches_the_analytic_gradient(kernel):
    h, truth = field(1024)
    n = height_to_normal(h, kernel=kernel, wrap=True)
    assert angle_deg(n, truth).mean() < 0.2


def test_world_size_and_strength_scale_the_slopes():
    h, _ = field(256)
    # doubling the world size halves the slopes; doubling strength doubles them back
    a = height_to_normal(h, world_size=2.0, strength=2.0, wrap=True)
    b = height_to_normal(h, wrap=True)
    assert np.allclose(a, b, atol=1e-6)
    c = height_to_normal(h, world_size=2.0, wrap=True)
    assert np.abs(c[..., 0]).max() < np.abs(b[..., 0]).max()


def test_wrap_versus_clamp_at_the_border():
    h, truth = field(128)
    wrapped = angle_deg(height_to_normal(h, wrap=True), truth)
    clamped = angle_deg(height_to_normal(h, wrap=False), truth)
    assert wrapped[:, 0].mean() < 0.1 < clamped[:, 0].mean()  # the field is periodic: wrapping is right


def test_height2normal_cli(tmp_path):
    h, truth = field(256)
    write_image(tmp_path / "h.exr", h.astype(np.float32), bits="float")
    out = tmp_path / "n.exr"
    r = CliRunner().invoke(cli, ["height2normal", str(tmp_path / "h.exr"), "-o", str(out), "--wrap", "--kernel", "scharr"])
    assert r.exit_code == 0, r.output
    img, _ = read_image(out)
    assert angle_deg(decode_normal(img), truth).mean() < 0.2
    again = CliRunner().invoke(cli, ["height2normal", str(tmp_path / "h.exr"), "-o", str(out)])
    assert again.exit_code == 1 and "--overwrite" in again.stderr


def _psnr(a, b):
    mse = np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2)
    return 10 * np.log10(1.0 / mse)


def test_color_self_bake_reproduces_the_texture(tmp_path):
    """Spot baked onto itself: the colour map is its texture inside the charts (PSNR >= 35 dB)."""
    for name in ("spot_triangulated.obj", "spot_texture.png"):
        shutil.copy(os.path.join(DATA, name), tmp_path / name)
    (tmp_path / "spot.mtl").write_text("newmtl spot\nmap_Kd spot_texture.png\n")
    obj = tmp_path / "spot.obj"
    obj.write_text("mtllib spot.mtl\nusemtl spot\n" + (tmp_path / "spot_triangulated.obj").read_text())
    tex, _ = read_image(tmp_path / "spot_texture.png")
    H, W = tex.shape[:2]
    rep = bake_files(str(obj), str(obj), str(tmp_path / "out"),
                     BakeOptions(width=W, height=H, maps=frozenset({MapKind.COLOR}), front=(0.001, True),
                                 rear=(0.001, True)))
    col, attrs = read_image(tmp_path / "out" / "color.png")
    r = bake_meshes(load_mesh(obj), load_mesh(obj), BakeOptions(width=W, height=H, maps=frozenset({MapKind.COLOR}),
                                                                 front=(0.001, True), rear=(0.001, True)))
    inside = r.coverage
    psnr = _psnr(col[inside][:, :3], tex[inside][:, :3])
    print(f"spot colour self-bake PSNR {psnr:.1f} dB over {inside.sum()} texels")
    assert psnr >= 35.0
    assert rep["counts"]["misses"] == 0


@pytest.mark.parametrize("name", ["perlin", "turbulence", "marble", "wood"])
def test_solid_textures_are_deterministic_and_in_range(name):
    p = np.random.default_rng(3).random((5000, 3)) * 2 - 1
    a = solid_color(name, p, seed=1)
    assert np.array_equal(a, solid_color(name, p, seed=1))
    assert not np.array_equal(a, solid_color(name, p, seed=2))
    assert a.shape == (5000, 3) and np.isfinite(a).all() and a.min() >= 0 and a.max() <= 1
    assert a.std() > 0.02  # it has a pattern


@pytest.fixture(scope="module")
def plane_scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("plane")
    write_plane_scene(d, 128)
    return d


def test_bump_png_decodes_to_the_heights(plane_scene, tmp_path):
    out = tmp_path / "o"
    r = CliRunner().invoke(cli, ["bake", str(plane_scene / "high.ply"), "--low", str(plane_scene / "low.obj"), "-o",
                                 str(out), "--res", "64", "--maps", "height,bump", "--front", "0.1", "--rear", "0.1",
                                 "--json"])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    bump, attrs = read_image(out / "bump.png")
    height, _ = read_image(out / "height.exr")
    assert bump.shape == (64, 64, 1)
    assert float(attrs["bakery:height_scale"]) == pytest.approx(rep["bump"]["scale"])
    assert float(attrs["bakery:height_offset"]) == pytest.approx(rep["bump"]["offset"])
    decoded = rep["bump"]["offset"] + rep["bump"]["scale"] * bump[..., 0]
    assert np.abs(decoded - height[..., 0]).max() <= rep["bump"]["scale"] / 65535 + 1e-7


def test_bake_with_mips_and_procedural_color(plane_scene, tmp_path):
    out = tmp_path / "o"
    r = CliRunner().invoke(cli, ["bake", str(plane_scene / "high.ply"), "--low", str(plane_scene / "low.obj"), "-o",
                                 str(out), "--res", "48x20", "--maps", "normal,color", "--color-source", "wood",
                                 "--mips", "--normal-variance", "--json", "--front", "0.1", "--rear", "0.1"])
    assert r.exit_code == 0, r.output
    n = len(level_sizes(20, 48))
    for i in range(1, n):
        img, attrs = read_image(out / f"normal_mip{i}.png")
        assert img.shape[:2] == level_sizes(20, 48)[i] and img.shape[2] == 4  # RGB + length
        assert int(attrs["bakery:mip_level"]) == i
        assert (out / f"color_mip{i}.png").exists()
    assert not (out / f"normal_mip{n}.png").exists()


def test_mips_cli_with_coverage_from_alpha(tmp_path):
    img = np.zeros((40, 30, 4), np.float32)
    img[..., :3] = [0.8, 0.2, 0.1]
    img[10:30, 5:20, 3] = 1.0
    img[img[..., 3] == 0, :3] = [0.0, 1.0, 0.0]  # background that must not bleed in
    write_image(tmp_path / "c.png", img, bits=8, linear=False)
    r = CliRunner().invoke(cli, ["mips", str(tmp_path / "c.png"), "--kind", "color", "-o", str(tmp_path / "m")])
    assert r.exit_code == 0, r.output
    files = sorted(os.listdir(tmp_path / "m"))
    assert len(files) == len(level_sizes(40, 30)) and files[0] == "c_mip0.png"
    lv2, _ = read_image(tmp_path / "m" / "c_mip2.png")
    assert np.allclose(lv2[2:7, 1:5, :3], [0.8, 0.2, 0.1], atol=2 / 255)
    r = CliRunner().invoke(cli, ["mips", str(tmp_path / "c.png"), "--kind", "color", "-o", str(tmp_path / "e"),
                                 "--container", "exr"])
    assert r.exit_code == 0 and len(read_mip_levels(tmp_path / "e" / "c_mips.exr")) == len(level_sizes(40, 30))


def test_rebake_mode_bakes_every_level(plane_scene, tmp_path):
    out = tmp_path / "o"
    r = CliRunner().invoke(cli, ["bake", str(plane_scene / "high.ply"), "--low", str(plane_scene / "low.obj"), "-o",
                                 str(out), "--res", "32", "--mips", "--mip-mode", "rebake", "--json", "--front", "0.1",
                                 "--rear", "0.1", "--container", "exr"])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["mips"]["mode"] == "rebake" and "rebake" in rep["timings"]
    levels = read_mip_levels(out / "normal_mips.exr")
    assert [lv.shape[:2] for lv in levels] == level_sizes(32, 32)


def test_vertex_colors_are_interpolated(tmp_path):
    import trimesh

    high = heightfield_high(32)
    x, y = high.vertices[:, 0], high.vertices[:, 1]
    rgb = np.stack([x, y, 0.5 * np.ones_like(x)], axis=1)  # linear colours
    srgb = np.where(rgb <= 0.0031308, rgb * 12.92, 1.055 * rgb ** (1 / 2.4) - 0.055)
    tm = trimesh.Trimesh(high.vertices, high.faces, vertex_colors=np.round(srgb * 255).astype(np.uint8), process=False)
    tm.export(tmp_path / "colored.ply")
    save_obj(tmp_path / "low.obj", unit_quad())
    rep = bake_files(str(tmp_path / "colored.ply"), str(tmp_path / "low.obj"), str(tmp_path / "o"),
                     BakeOptions(width=32, height=32, maps=frozenset({MapKind.COLOR}), front=(0.1, False),
                                 rear=(0.1, False)))
    col, _ = read_image(tmp_path / "o" / "color.png")
    u, v = texel_centers_uv(32, 32)
    U, V = np.meshgrid(u, v)
    want = np.stack([U, V, np.full_like(U, 0.5)], axis=-1)
    want_srgb = np.where(want <= 0.0031308, want * 12.92, 1.055 * want ** (1 / 2.4) - 0.055)
    assert np.abs(col - want_srgb).max() < 3 / 255  # 8-bit input colours, dithered 8-bit output
    assert rep["settings"]["color_source"] == "auto"
