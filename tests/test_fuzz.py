"""Malformed files as a new user makes them: seeded mutations (tests/fuzz_files.py) of small OBJ,
PLY (binary and ASCII), GLB and glTF files, each baked as the high and as the low. Every run ends
with exit 0 and finite maps, or exit 1 and one line that says what is wrong in the file's own
terms (no Python exception text, no warning, no traceback), with nothing written; each run
bounded in time."""

import re
import signal

import numpy as np
import pytest
from click.testing import CliRunner

from bakery.io.imageio import read_image
from cli.main import cli
from tests.fuzz_files import mutate, seeds

PYTHON = re.compile(r"Traceback|\b[A-Z][A-Za-z]*(Error|Exception|Warning)\b|unpack|out of bounds|list index|"
                    r"expected \d|got \d|object has no|NoneType|invalid value encountered|overflow encountered|"
                    r"Errno")


class _Slow(Exception):
    pass


def _alarm(signum, frame):
    raise _Slow()


@pytest.mark.parametrize("seed", [0, 1])
def test_mutated_files_fail_in_one_line_or_bake_finite_maps(tmp_path, seed):
    base = seeds(tmp_path)
    good = {"high": tmp_path / "m.ply", "low": tmp_path / "m.obj"}
    rng = np.random.default_rng(seed)
    problems, outcomes = [], {0: 0, 1: 0}
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        for i in range(80):
            name = list(base)[i % len(base)]
            what, data = mutate(name, base[name], rng)
            f = tmp_path / f"x{i}{name[name.rindex('.'):]}"
            f.write_bytes(data)
            for role in ("high", "low"):
                out = tmp_path / f"out{i}{role}"
                args = ["bake", str(f if role == "high" else good["high"]), "--low",
                        str(f if role == "low" else good["low"]), "-o", str(out), "--res", "16", "--front", "0.2",
                        "--rear", "0.2", "--maps", "normal,height", "-q"]
                signal.alarm(60)
                try:
                    r = CliRunner().invoke(cli, args)
                except _Slow:
                    problems.append((name, what, role, "took over 60 s"))
                    continue
                finally:
                    signal.alarm(0)
                msg = (r.output or "").strip()
                where = (name, what, role, r.exit_code, msg[:200])
                if r.exit_code not in (0, 1):
                    problems.append(where + (repr(r.exception)[:200],))
                    continue
                outcomes[r.exit_code] += 1
                if r.exit_code == 1:
                    if len(msg.splitlines()) != 1 or not msg.startswith("bakery: error:") or PYTHON.search(msg):
                        problems.append(where)
                    if out.exists():
                        problems.append(where + ("wrote files",))
                else:
                    if msg:
                        problems.append(where + ("printed with -q",))
                    h = read_image(str(out / "height.exr"))[0]
                    n = read_image(str(out / "normal.png"))[0]
                    if not (np.isfinite(h).all() and np.isfinite(n).all()):
                        problems.append(where + ("non-finite map",))
    finally:
        signal.signal(signal.SIGALRM, old)
    assert not problems, problems[:10]
    assert outcomes[0] > 5 and outcomes[1] > 50, outcomes  # both kinds of outcome are exercised


def _one_line(tmp_path, high, low=None):
    out = tmp_path / "o"
    args = ["bake", str(high), "--low", str(low or tmp_path / "m.obj"), "-o", str(out), "--res", "16", "-q"]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 1 and not out.exists(), r.output
    (line,) = r.output.strip().splitlines()
    assert not PYTHON.search(line), line
    return line


def test_the_messages_say_what_is_wrong_in_the_files_terms(tmp_path):
    import json

    base = seeds(tmp_path)
    (tmp_path / "head.glb").write_bytes(base["m.glb"][:12])
    assert "the GLB ends after its 12-byte header: no JSON chunk" in _one_line(tmp_path, tmp_path / "head.glb")
    (tmp_path / "noend.ply").write_bytes(base["m.ply"].replace(b"end_header", b"end_hedaer"))
    assert "the PLY header has no end_header line" in _one_line(tmp_path, tmp_path / "noend.ply")
    doc = json.loads(base["m.gltf"])
    doc["accessors"][0]["bufferView"] = 99
    (tmp_path / "view.gltf").write_text(json.dumps(doc))
    assert f"accessor 0 names bufferView 99; the file has {len(doc['bufferViews'])}" in _one_line(
        tmp_path, tmp_path / "view.gltf")
    doc = json.loads(base["m.gltf"])
    doc["nodes"][0]["children"] = [0]
    (tmp_path / "cycle.gltf").write_text(json.dumps(doc))
    assert "the node tree has a cycle" in _one_line(tmp_path, tmp_path / "cycle.gltf")
    (tmp_path / "huge.obj").write_text(base["m.obj"].decode().replace("v 0", "v 1e308", 1))
    assert "beyond" in _one_line(tmp_path, tmp_path / "huge.obj")


@pytest.mark.parametrize("uri, word", [("https://example.com/m.bin", "URL"), ("/etc/m.bin", "absolute path"),
                                       ("file:///etc/m.bin", "URL")])
def test_gltf_buffers_and_images_come_only_from_data_uris_and_relative_paths(tmp_path, uri, word):
    import json

    base = seeds(tmp_path)
    doc = json.loads(base["m.gltf"])
    doc["buffers"][0]["uri"] = uri
    (tmp_path / "far.gltf").write_text(json.dumps(doc))
    line = _one_line(tmp_path, tmp_path / "far.gltf")
    assert word in line and "buffer 0" in line
    doc = json.loads(base["m.gltf"])
    doc["images"] = [{"uri": uri}]
    (tmp_path / "img.gltf").write_text(json.dumps(doc))
    assert word in _one_line(tmp_path, tmp_path / "img.gltf")
