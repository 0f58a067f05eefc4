"""The `bakery` command: exit codes, atomic outputs, --overwrite, bad inputs."""

import json
import os

import numpy as np
import pytest
from click.testing import CliRunner

from bakery.io.imageio import read_image
from bakery.mesh import Mesh, save_obj, save_ply
from bakery.scenes import heightfield_high, unit_quad, write_plane_scene
from cli.main import cli


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("scene")
    write_plane_scene(d, 64)
    return d


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def bake_args(scene, out, *extra):
    return ["bake", scene / "high.ply", "--low", scene / "low.obj", "-o", out, "--res", "64", "--front", "0.1",
            "--rear", "0.1", *extra]


def test_bake_writes_maps_and_report(scene, tmp_path):
    out = tmp_path / "out"
    r = run(*bake_args(scene, out, "--quiet"))
    assert r.exit_code == 0, r.output
    assert r.output == ""
    assert sorted(os.listdir(out)) == ["height.exr", "normal.png", "report.json"]
    rep = json.loads((out / "report.json").read_text())
    assert set(rep) >= {"settings", "timings", "counts", "height", "warnings"}
    assert set(rep["timings"]) == {"load", "tangents", "sample", "raycast", "encode", "dilate", "write"}
    for key in ("texels", "samples", "rays", "misses", "backface_hits", "degenerate_triangles"):
        assert key in rep["counts"]
    assert rep["counts"]["texels"] == 64 * 64
    img, attrs = read_image(out / "normal.png")
    assert img.shape == (64, 64, 3) and np.isfinite(img).all()


def test_json_flag_prints_report(scene, tmp_path):
    r = run(*bake_args(scene, tmp_path / "o", "--json", "--maps", "height"))
    assert r.exit_code == 0
    rep = json.loads(r.stdout)
    assert "tangents" not in rep["timings"]  # a height-only bake computes no tangents
    assert sorted(os.listdir(tmp_path / "o")) == ["height.exr", "report.json"]


def test_refuses_to_overwrite_then_overwrites(scene, tmp_path):
    out = tmp_path / "out"
    assert run(*bake_args(scene, out, "-q")).exit_code == 0
    before = (out / "normal.png").read_bytes()
    (out / "normal.png").write_bytes(b"keep me")
    r = run(*bake_args(scene, out, "-q"))
    assert r.exit_code == 1
    assert "--overwrite" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert (out / "normal.png").read_bytes() == b"keep me"
    assert run(*bake_args(scene, out, "-q", "--overwrite")).exit_code == 0
    assert (out / "normal.png").read_bytes() == before  # deterministic: byte-identical
    assert sorted(os.listdir(out)) == ["height.exr", "normal.png", "report.json"]  # no temp files left


@pytest.mark.parametrize("fmt,name", [("png8", "normal.png"), ("exr", "normal.exr")])
def test_formats(scene, tmp_path, fmt, name):
    r = run(*bake_args(scene, tmp_path / "o", "-q", "--format", fmt))
    assert r.exit_code == 0
    img, _ = read_image(tmp_path / "o" / name)
    assert img.shape == (64, 64, 3) and np.isfinite(img).all()


def test_dx_flips_green(scene, tmp_path):
    assert run(*bake_args(scene, tmp_path / "gl", "-q", "--format", "exr")).exit_code == 0
    assert run(*bake_args(scene, tmp_path / "dx", "-q", "--format", "exr", "--convention", "dx")).exit_code == 0
    gl, _ = read_image(tmp_path / "gl" / "normal.exr")
    dx, _ = read_image(tmp_path / "dx" / "normal.exr")
    assert np.allclose(gl[..., 0], dx[..., 0]) and np.allclose(gl[..., 2], dx[..., 2])
    assert np.allclose(gl[..., 1], 1.0 - dx[..., 1], atol=1e-3)
    assert np.abs(gl[..., 1] - 0.5).max() > 0.05  # the map has some green to flip


def _write(path, text):
    path.write_text(text)
    return path


BAD_LOWS = {
    "missing": None,
    "corrupt": b"\x00\xff garbage \x13\x37" * 50,
    "empty": b"",
    "no-faces": "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\n",
    "nan": "v 0 0 nan\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n",
    "index-out-of-range": "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 9/3\n",
}


@pytest.mark.parametrize("case", list(BAD_LOWS))
def test_bad_low_gives_one_line_and_no_output(scene, tmp_path, case):
    low = tmp_path / "bad.obj"
    content = BAD_LOWS[case]
    if isinstance(content, bytes):
        low.write_bytes(content)
    elif isinstance(content, str):
        low.write_text(content)
    out = tmp_path / "out"
    r = run("bake", scene / "high.ply", "--low", low, "-o", out, "--res", "32")
    assert r.exit_code == 1, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bakery: error:"), r.stderr
    assert "Traceback" not in r.output
    assert not out.exists()


@pytest.mark.parametrize("case", ["corrupt", "empty", "nan"])
def test_bad_high_gives_one_line_and_no_output(scene, tmp_path, case):
    high = tmp_path / "bad.ply"
    if case == "corrupt":
        high.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 99\nproperty float x\nend_header\n\x01\x02")
    elif case == "empty":
        high.write_bytes(b"")
    else:
        m = heightfield_high(8)
        v = m.vertices.copy()
        v[3, 1] = np.nan
        save_ply(high, Mesh(vertices=v, faces=m.faces))
    out = tmp_path / "out"
    r = run("bake", high, "--low", scene / "low.obj", "-o", out, "--res", "32")
    assert r.exit_code == 1, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bakery: error:"), r.stderr
    assert not out.exists()


def test_misaligned_meshes_fail_cleanly(scene, tmp_path):
    far = tmp_path / "far.obj"
    q = unit_quad()
    save_obj(far, Mesh(vertices=q.vertices + [0, 0, 5], faces=q.faces, normals=q.normals, uv=q.uv))
    r = run("bake", scene / "high.ply", "--low", far, "-o", tmp_path / "out", "--res", "16", "--front", "0.1", "--rear", "0.1")
    assert r.exit_code == 1 and "no ray hit" in r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args", [["--res", "abc"], ["--maps", "albedo"], ["--front", "-3"], ["--supersample", "0"],
                                  ["--format", "jpg"]])
def test_bad_usage_exits_2(scene, tmp_path, args):
    r = run(*bake_args(scene, tmp_path / "o"), *args)
    assert r.exit_code == 2, r.output
    assert not (tmp_path / "o").exists()


def test_demo_runs(tmp_path):
    r = run("demo", tmp_path / "demo", "--res", "128", "-q")
    assert r.exit_code == 0, r.output
    rep = json.loads((tmp_path / "demo" / "report.json").read_text())
    assert rep["counts"]["misses"] == 0 and rep["counts"]["texels"] > 0.9 * 128 * 128
    img, _ = read_image(tmp_path / "demo" / "normal.png")
    assert np.isfinite(img).all() and img[..., 2].min() > 0.5  # normals point out of the surface


def test_low_without_uvs_is_parameterized_only(scene, tmp_path):
    low = tmp_path / "nouv.obj"
    low.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n")
    out = tmp_path / "out"
    r = run("bake", scene / "high.ply", "--low", low, "-o", out, "--res", "64", "--uv", "planar", "--json")
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert "parameterize" in rep["timings"] and "simplify" not in rep["timings"]
    assert rep["uv"]["flipped_triangles"] == 0 and rep["uv"]["overlapping_texels"] == 0
    assert {"low.glb", "low.obj", "low.mtl", "normal.png"} <= set(os.listdir(out))


def test_low_with_uvs_skips_simplify_and_parameterize(scene, tmp_path):
    r = run(*bake_args(scene, tmp_path / "o", "--json"))
    rep = json.loads(r.stdout)
    assert "simplify" not in rep["timings"] and "parameterize" not in rep["timings"]
    assert "uv" not in rep and not (tmp_path / "o" / "low.glb").exists()


def test_low_options_need_no_low(scene, tmp_path):
    r = run(*bake_args(scene, tmp_path / "o", "--faces", "100"))
    assert r.exit_code == 2 and "apply only" in r.output


def _glb_without_meshes(path):
    import struct

    doc = json.dumps({"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"name": "empty"}],
                      "scene": 0}).encode()
    doc += b" " * (-len(doc) % 4)
    path.write_bytes(struct.pack("<III", 0x46546C67, 2, 20 + len(doc)) + struct.pack("<II", len(doc), 0x4E4F534A) + doc)
    return path


@pytest.mark.parametrize("case", ["glb-without-meshes-high", "glb-without-meshes-low", "high-index-out-of-range",
                                  "high-inf", "output-under-a-file"])
def test_more_bad_input_is_one_named_line_and_nothing_written(scene, tmp_path, case):
    high, low, out = scene / "high.ply", scene / "low.obj", tmp_path / "out"
    expect = {"glb-without-meshes-high": "no triangles", "glb-without-meshes-low": "no triangles",
              "high-index-out-of-range": "refers to a vertex", "high-inf": "NaN or Inf",
              "output-under-a-file": "is a file, not a folder"}[case]
    if case.startswith("glb"):
        glb = _glb_without_meshes(tmp_path / "empty.glb")
        high, low = (glb, low) if case.endswith("high") else (high, glb)
    elif case == "high-index-out-of-range":
        high = _write(tmp_path / "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")
    elif case == "high-inf":
        m = heightfield_high(8)
        v = m.vertices.copy()
        v[5, 2] = np.inf
        high = tmp_path / "inf.ply"
        save_ply(high, Mesh(vertices=v, faces=m.faces))
    else:
        (tmp_path / "file").write_text("x")
        out = tmp_path / "file" / "out"
    r = run("bake", high, "--low", low, "-o", out, "--res", "16", "--front", "0.1", "--rear", "0.1")
    assert r.exit_code == 1, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bakery: error:") and expect in lines[0], r.stderr
    assert not out.exists() and sorted(os.listdir(tmp_path)) in ([], ["bad.obj"], ["empty.glb"], ["inf.ply"], ["file"])


def test_strict_exits_1_when_a_chart_mostly_misses(tmp_path):
    m = heightfield_high(32)
    v = m.vertices.copy()
    v[:, 2] += 0.4
    save_ply(tmp_path / "high.ply", Mesh(vertices=v, faces=m.faces))
    save_obj(tmp_path / "low.obj", unit_quad())
    v[:32 * 33 // 3, 2] -= 0.4  # a third of the rows within reach
    save_ply(tmp_path / "part.ply", Mesh(vertices=v, faces=m.faces))
    args = ["--low", tmp_path / "low.obj", "--res", "32", "--front", "0.05", "--rear", "0.05"]
    r = run("bake", tmp_path / "part.ply", "-o", tmp_path / "warned", *args)
    assert r.exit_code == 0 and "mostly found no surface" in r.output and "--front 0.6" in r.output
    r = run("bake", tmp_path / "part.ply", "-o", tmp_path / "strict", "--strict", *args)
    assert r.exit_code == 1 and not (tmp_path / "strict").exists()
    assert len(r.stderr.strip().splitlines()) == 1 and "mostly found no surface" in r.stderr
