"""What a user reads: warnings that name what to do, summaries, reports, and help in order."""

import json
import os

import numpy as np
import pytest
from click.testing import CliRunner

from bakery.io.imageio import read_image
from bakery.mesh import Mesh, save_obj, save_ply
from bakery.scenes import heightfield_high, unit_quad, uv_sphere, write_plane_scene
from cli.main import cli


def run(*args, **kw):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False, **kw)


@pytest.fixture(scope="module")
def plane(tmp_path_factory):
    d = tmp_path_factory.mktemp("plane")
    write_plane_scene(d, 48)
    return d


def _faceted(mesh: Mesh) -> Mesh:
    """The mesh with one normal per face, as some exporters write it (f 1//1 2//1 3//1)."""
    tri = mesh.vertices[mesh.faces].reshape(-1, 3)
    n = np.cross(tri[1::3] - tri[0::3], tri[2::3] - tri[0::3])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return Mesh(vertices=tri, faces=np.arange(len(tri)).reshape(-1, 3), normals=np.repeat(n, 3, axis=0))


def test_a_faceted_high_is_named_with_the_option_that_smooths_it(tmp_path):
    sphere = uv_sphere(32, 16, radius=1.0)
    high = tmp_path / "faceted.obj"
    save_obj(high, _faceted(sphere))
    save_obj(tmp_path / "low.obj", sphere)
    args = ["bake", high, "--low", tmp_path / "low.obj", "--res", 64, "--maps", "object_normal", "--front", 0.05,
            "--rear", 0.05]
    r = run(*args, "-o", tmp_path / "a", "--json")
    warn = [w for w in json.loads(r.stdout)["warnings"] if "faceted" in w]
    assert len(warn) == 1 and "--high-normals angle" in warn[0]
    r = run(*args, "-o", tmp_path / "b", "--json", "--high-normals", "angle")
    assert not [w for w in json.loads(r.stdout)["warnings"] if "faceted" in w]
    # smoothed, the object normals are the sphere's: far closer than the facets'
    u, v = np.meshgrid((np.arange(64) + 0.5) / 64, 1 - (np.arange(64) + 0.5) / 64)
    errs = []
    for d in ("a", "b"):
        img, _ = read_image(tmp_path / d / "object_normal.png")
        n = img * 2 - 1
        lon, lat = 2 * np.pi * u, np.pi * (v - 0.5)
        truth = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], -1)
        dot = np.abs((n * truth).sum(-1)) / np.linalg.norm(n, axis=-1)
        errs.append(np.degrees(np.arccos(np.clip(dot, -1, 1)))[8:-8].mean())
    # (the axes of uv_sphere are not assumed: the faceted map is off by the facets either way)
    assert errs[1] < errs[0]
    # a box exported with face normals is flat where it is faceted: no warning
    from bakery.scenes import hard_cube

    box = tmp_path / "box.obj"
    save_obj(box, hard_cube())
    r = run("bake", box, "--low", box, "-o", tmp_path / "c", "--res", 32, "--json")
    assert not [w for w in json.loads(r.stdout)["warnings"] if "faceted" in w]


def test_a_low_without_normals_is_written_with_the_normals_used(plane, tmp_path):
    low = tmp_path / "low.obj"
    low.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
    r = run("bake", plane / "high.ply", "--low", low, "-o", tmp_path / "o", "--res", 32, "--front", 0.1, "--rear", 0.1)
    assert r.exit_code == 0
    assert {"low.glb", "low.obj", "low.mtl"} <= set(os.listdir(tmp_path / "o"))
    assert "written with the low to low.glb and low.obj" in r.stderr
    assert "-> " + str(tmp_path / "o" / "low.glb") in r.stderr  # the summary says where
    text = (tmp_path / "o" / "low.obj").read_text()
    assert "\nvn " in text


def test_a_low_bigger_than_the_high_is_named(plane, tmp_path):
    big = tmp_path / "big.obj"
    save_obj(big, uv_sphere(64, 32))
    small = tmp_path / "small.obj"
    save_obj(small, uv_sphere(8, 4))
    r = run("bake", small, "--low", big, "-o", tmp_path / "p", "--res", 16, "--json", "--maps", "height")
    assert r.exit_code == 0
    assert any("more triangles" in w and "wrong way round" in w for w in json.loads(r.stdout)["warnings"])


def test_misses_over_a_percent_are_named_with_the_distances_that_reach(tmp_path):
    m = heightfield_high(32)
    v = m.vertices.copy()
    # a tenth of the rows lifted out of reach: no chart is mostly missed, 10 % of the texels are
    v[: 33 * 3, 2] += 0.3
    save_ply(tmp_path / "high.ply", Mesh(vertices=v, faces=m.faces))
    save_obj(tmp_path / "low.obj", unit_quad())
    r = run("bake", tmp_path / "high.ply", "--low", tmp_path / "low.obj", "-o", tmp_path / "o", "--res", 64,
            "--front", 0.1, "--rear", 0.1, "--json")
    warn = [w for w in json.loads(r.stdout)["warnings"] if "found no surface" in w]
    assert len(warn) == 1 and "chart texels" in warn[0] and "--front 0.4" in warn[0], warn
    assert "reach the high" in warn[0]
    # with the distances it names, nothing is missed
    front = warn[0].split("--front ")[1].split()[0]
    r = run("bake", tmp_path / "high.ply", "--low", tmp_path / "low.obj", "-o", tmp_path / "p", "--res", 64,
            "--front", front, "--rear", 0.1, "--json")
    assert json.loads(r.stdout)["counts"]["miss_texels"] == 0


def test_overlapping_uvs_are_located_and_marked(plane, tmp_path):
    # two quads' worth of triangles, the second folded over the first's lower-left corner
    low = tmp_path / "overlap.obj"
    low.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 0\nvn 0 0 1\n"
                   "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.25 0.25\n"
                   "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\nf 1/1/1 2/2/1 5/5/1\n")
    r = run("bake", plane / "high.ply", "--low", low, "-o", tmp_path / "o", "--res", 64, "--front", 0.1, "--rear", 0.1,
            "--maps", "normal,misses", "--json")
    assert r.exit_code == 0
    warn = [w for w in json.loads(r.stdout)["warnings"] if "overlapping UV" in w]
    assert len(warn) == 1 and "low triangles: 0, 2" in warn[0] and "UV box u 0..1" in warn[0], warn
    assert "yellow in misses.png" in warn[0]
    img, attrs = read_image(tmp_path / "o" / "misses.png")
    yellow = (img[..., 0] > 0.9) & (img[..., 1] > 0.9) & (img[..., 2] < 0.1)
    rows, cols = np.nonzero(yellow)
    assert yellow.sum() > 50 and "yellow" in attrs["bakery:legend"]
    # inside the folded triangle's UVs (0,0), (1,0), (0.25,0.25): the bottom of the map
    assert rows.min() >= 64 * 0.7 and np.all((cols + 0.5) / 64 <= 1.0)


def test_ao_rays_are_per_texel_whatever_the_supersampling(tmp_path):
    from bakery.scenes import Trench

    trench = Trench(1.0)
    save_ply(tmp_path / "high.ply", trench.high())
    save_obj(tmp_path / "low.obj", trench.low())
    reports = {}
    for k in (1, 4):
        r = run("bake", tmp_path / "high.ply", "--low", tmp_path / "low.obj", "--res", 32, "--front", 0.01, "--rear",
                0.01, "--maps", "ao", "--ao-rays", 64, "--ao-distance", 1000, "--supersample", k, "-o",
                tmp_path / f"k{k}", "--json")
        reports[k] = json.loads(r.stdout)
        assert "occlusion" in reports[k]["timings"]  # the AO rays' own stage
    texels = reports[1]["counts"]["texels"]
    assert reports[1]["counts"]["ao_rays"] == texels * 64 == reports[4]["counts"]["ao_rays"]
    from bakery.conventions import texel_centers_uv

    _, v = texel_centers_uv(32, 32)
    err = {}
    for k in (1, 4):
        img, _ = read_image(tmp_path / f"k{k}" / "ao.png")
        err[k] = np.sqrt(((img[..., 0] - trench.ao(v)[:, None]) ** 2).mean())
    # the same rays a texel, spread over its 16 samples: as accurate as one sample's 64
    assert err[4] < 1.25 * err[1] and err[4] < 0.03, err


def test_reports_name_their_inputs_version_and_command(plane, tmp_path):
    r = run("bake", plane / "high.ply", "--low", plane / "low.obj", "-o", tmp_path / "o", "--res", 16, "--front", 0.1,
            "--rear", 0.1, "-q")
    assert r.exit_code == 0
    rep = json.loads((tmp_path / "o" / "report.json").read_text())
    assert rep["inputs"] == {"high": str(plane / "high.ply"), "low": str(plane / "low.obj")}
    from bakery import __version__

    assert rep["bakery"]["version"] == __version__
    assert rep["bakery"]["command"][:2] == ["bakery", "bake"] and "--res" in rep["bakery"]["command"]


def test_the_summary_gives_the_bake_and_the_preview_apart(plane, tmp_path):
    r = run("bake", plane / "high.ply", "--low", plane / "low.obj", "-o", tmp_path / "o", "--res", 32, "--front", 0.1,
            "--rear", 0.1, "--preview")
    assert r.exit_code == 0
    first = r.stderr.splitlines()[0]
    assert " s, preview " in first and first.startswith("baked 1,024 texels")
    rep = json.loads((tmp_path / "o" / "report.json").read_text())
    bake_s = sum(v for k, v in rep["timings"].items() if k != "preview")
    assert f"in {bake_s:.2f} s, preview {rep['timings']['preview']:.2f} s" in first


def test_a_generated_low_is_summed_up(tmp_path):
    save_ply(tmp_path / "high.ply", uv_sphere(64, 32))
    r = run("bake", tmp_path / "high.ply", "-o", tmp_path / "o", "--res", 64, "--faces", 400)
    assert r.exit_code == 0, r.output
    line = next(ln for ln in r.stderr.splitlines() if ln.strip().startswith("low (made by bakery"))
    rep = json.loads((tmp_path / "o" / "report.json").read_text())
    assert f"{rep['counts']['low_triangles']:,} triangles, {rep['uv']['chart_count']} charts" in line
    assert str(tmp_path / "o" / "low.glb") in line and str(tmp_path / "o" / "low.obj") in line


def test_help_reads_in_order():
    r = run("--help")
    assert "Start with `bakery demo`" in r.output
    commands = r.output.split("Commands:")[1]
    assert "..." not in commands  # no summary cut mid-sentence
    r = run("bake", "--help")
    order = [r.output.index(t) for t in ("Inputs and outputs:", "Maps:", "Rays:", "Quality:", "Making the low")]
    assert order == sorted(order)
    assert r.output.index("--res") < r.output.index("--faces") and r.output.index("--maps") < r.output.index("--uv ")
    assert "bounding-box diagonal with % or d" in r.output
    assert "thickness maps" in " ".join(r.output.split())  # what --format governs
    for opt in ("--res", "--maps", "--supersample", "--padding", "--format", "--ao-rays", "--uv-timeout"):
        block = r.output.split(opt, 1)[1].split("\n  -", 1)[0]
        assert "default:" in block, opt
    assert "--preview" not in run("demo", "--help").output


def test_verbose_is_taken_after_the_command(plane, tmp_path):
    r = run("bake", plane / "high.ply", "--low", plane / "low.obj", "-o", tmp_path / "o", "--res", 8, "--front", 0.1,
            "--rear", 0.1, "-q", "--verbose")
    assert r.exit_code == 0, r.output


def test_config_print_holds_settings_only():
    r = run("config", "--print", "--overwrite", "--quiet", "--json")
    assert r.exit_code == 0
    for key in ("overwrite", "quiet", "json", "verbose"):
        assert f"\n{key} =" not in r.output


def test_preview_takes_a_folder_does_turntable_sheets_and_refuses_the_wrong_map(plane, tmp_path):
    r = run("bake", plane / "high.ply", "--low", plane / "low.obj", "-o", tmp_path / "b", "--res", 32, "--front", 0.1,
            "--rear", 0.1, "--maps", "normal,height", "-q")
    assert r.exit_code == 0
    (tmp_path / "p").mkdir()
    r = run("preview", plane / "low.obj", "--normal", tmp_path / "b" / "normal.png", "-o", tmp_path / "p", "--size",
            "64x48", "-q")
    assert r.exit_code == 0 and os.listdir(tmp_path / "p") == ["preview.png"]
    r = run("preview", plane / "low.obj", "--normal", tmp_path / "b" / "normal.png", "--high", plane / "high.ply",
            "--compare", "--turntable", 3, "-o", tmp_path / "t" / "sheet.png", "--size", "64x48", "-q")
    assert r.exit_code == 0, r.output
    assert sorted(os.listdir(tmp_path / "t")) == [f"sheet_00{i}.{e}" for i in range(3) for e in ("json", "png")]
    r = run("preview", plane / "low.obj", "--normal", tmp_path / "b" / "height.exr", "-o", tmp_path / "x.png")
    assert r.exit_code == 2 and "height map" in r.output and "--displace" in r.output
    assert not (tmp_path / "x.png").exists()


def test_the_demo_runs_twice_and_defaults_its_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for _ in range(2):
        r = run("demo", "--res", 64, "-q")
        assert r.exit_code == 0, r.output
    assert (tmp_path / "bakery-demo" / "preview.png").exists()
    # a folder that holds something else than a demo is not replaced without --overwrite
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "normal.png").write_bytes(b"mine")
    r = run("demo", tmp_path / "mine", "--res", 64, "-q")
    assert r.exit_code == 1 and (tmp_path / "mine" / "normal.png").read_bytes() == b"mine"
    assert not (tmp_path / "mine" / "scene").exists()


def test_batch_says_a_missing_input_as_bake_does(tmp_path):
    (tmp_path / "m.toml").write_text('[[asset]]\nname = "x"\nhigh = "gone.ply"\n')
    r = run("batch", tmp_path / "m.toml", "-q")
    assert r.exit_code == 1
    res = json.loads((tmp_path / "m.batch.json").read_text())
    bake = run("bake", tmp_path / "gone.ply", "-o", tmp_path / "o")
    assert res["assets"][0]["error"] == bake.stderr.strip().removeprefix("bakery: error: ")
