"""Settings files (--config, `bakery config --print`), --name, and the conventions written into
the report and low.glb."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from bakery.mesh import _gltf_document
from bakery.scenes import write_plane_scene
from cli.main import cli


@pytest.fixture(scope="module")
def plane(tmp_path_factory):
    d = tmp_path_factory.mktemp("plane")
    return write_plane_scene(d, 24)


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def _settings(out, name="report.json"):
    return json.loads((out / name).read_text())["settings"]


def test_config_file_sets_defaults_and_flags_override(plane, tmp_path):
    high, low = plane
    cfg = tmp_path / "asset.toml"
    cfg.write_text('[bake]\nres = 40\nmaps = "normal,height,bump"\nao-rays = 8\nsupersample = 2\n'
                   f'low = "{low}"\nfront = 0.1\nrear = "0.1"\n')
    r = run("bake", high, "--config", cfg, "-o", tmp_path / "a", "--quiet")
    assert r.exit_code == 0, r.output
    s = _settings(tmp_path / "a")
    assert s["width"] == 40 and s["supersample"] == 2 and "bump" in s["maps"] and s["front"] == 0.1
    r = run("bake", high, "--config", cfg, "-o", tmp_path / "b", "--quiet", "--supersample", "1", "--res", "16")
    assert r.exit_code == 0, r.output
    s = _settings(tmp_path / "b")
    assert s["width"] == 16 and s["supersample"] == 1 and "bump" in s["maps"]


def test_relative_paths_in_a_config_are_relative_to_it(plane, tmp_path):
    high, low = plane
    (tmp_path / "sub").mkdir()
    cfg = tmp_path / "sub" / "asset.toml"
    cfg.write_text('[bake]\nres = 16\nlow = "../low.obj"\noutput = "../out"\nfront = 0.1\nrear = 0.1\n')
    import shutil

    shutil.copy(low, tmp_path / "low.obj")
    r = run("bake", high, "--config", cfg, "--quiet")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "out" / "normal.png").exists()


@pytest.mark.parametrize("text,words", [("[bake]\nresolution = 5\n", "unknown key 'resolution'"),
                                        ("[low]\nres = 5\n", "unknown key 'res'"),
                                        ("[bake]\nres = 5\n[extra]\nx = 1\n", "unknown table 'extra'"),
                                        ("[bake\n", "not valid TOML")])
def test_config_errors_name_the_key_and_the_file(plane, tmp_path, text, words):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    r = run("bake", plane[0], "--config", cfg, "-o", tmp_path / "o")
    assert r.exit_code == 2 and words in r.output and "bad.toml" in r.output
    assert not (tmp_path / "o").exists()


def test_config_print_round_trips(plane, tmp_path):
    high, low = plane
    r = run("config", "--print", "--quality", "production", "--res", "24", "--light", "1,2,3", "--maps",
            "normal,height,light", "--front", "0.1", "--rear", "0.1")
    assert r.exit_code == 0, r.output
    text = r.output
    assert "[bake]" in text and "[low]" in text and 'order = "uv-first"' in text and "supersample = 4" in text
    (tmp_path / "p.toml").write_text(text)
    a = run("bake", high, "--low", low, "--config", tmp_path / "p.toml", "-o", tmp_path / "a", "--quiet")
    b = run("bake", high, "--low", low, "--quality", "production", "--res", "24", "--light", "1,2,3", "--maps",
            "normal,height,light", "--front", "0.1", "--rear", "0.1", "-o", tmp_path / "b", "--quiet")
    assert a.exit_code == 0 and b.exit_code == 0, a.output + b.output
    sa, sb = _settings(tmp_path / "a"), _settings(tmp_path / "b")
    sb.pop("quality")
    assert sa == sb
    assert (tmp_path / "a" / "normal.png").read_bytes() == (tmp_path / "b" / "normal.png").read_bytes()
    assert run("config").exit_code == 2


def test_name_prefixes_every_file_and_conventions_are_recorded(plane, tmp_path):
    high, _ = plane
    r = run("bake", high, "-o", tmp_path / "o", "--res", "16", "--name", "crate", "--quiet", "--convention", "dx")
    assert r.exit_code == 0, r.output
    names = sorted(p.name for p in (tmp_path / "o").iterdir())
    assert names == ["crate_height.exr", "crate_low.glb", "crate_low.mtl", "crate_low.obj", "crate_normal.png",
                     "crate_report.json"]
    assert "mtllib crate_low.mtl" in (tmp_path / "o" / "crate_low.obj").read_text()
    conv = json.loads((tmp_path / "o" / "crate_report.json").read_text())["conventions"]
    assert conv["normal_green"].startswith("-Y") and "MikkTSpace" in conv["tangent_space"]
    assert "bottom-left" in conv["uv_origin"] and "B = sign * cross(N, T)" in conv["bitangent"]
    doc, _ = _gltf_document(str(tmp_path / "o" / "crate_low.glb"))
    assert doc["asset"]["extras"]["bakery"]["conventions"] == conv
    assert run("bake", high, "-o", tmp_path / "p", "--name", "../x").exit_code == 2
