"""Ctrl-C and SIGTERM at any moment of a bake or a batch: nothing half-written, nothing stale, one
line, the shell's exit code; --overwrite replaces the whole earlier bake."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from bakery.scenes import write_plane_scene

BAKERY = [sys.executable, "-m", "cli"]
PARTIAL = ".bakery-staging-"


def _listing(folder):
    """{relative path: bytes} of every file under folder."""
    out = {}
    for root, _, files in os.walk(folder):
        for f in files:
            p = os.path.join(root, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, folder)] = fh.read()
    return out


@pytest.fixture(scope="module")
def plane(tmp_path_factory):
    d = tmp_path_factory.mktemp("plane")
    write_plane_scene(d, 96)
    return d


def _bake(plane, out, *extra):
    return BAKERY + ["bake", str(plane / "high.ply"), "--low", str(plane / "low.obj"), "-o", str(out), "--res", "1024",
                     "--front", "0.1", "--rear", "0.1", *extra]


def _foreground():
    """In the child: Ctrl-C as at a terminal, even when the tests run as a background job (whose
    commands inherit an ignored SIGINT, which bakery keeps ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _interrupt(cmd, after, sig, group=False, **kw):
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=group,
                         preexec_fn=_foreground, **kw)
    time.sleep(after)
    if group:
        os.killpg(p.pid, sig)
    else:
        p.send_signal(sig)
    out, err = p.communicate(timeout=120)
    return p.returncode, out, err


def test_an_interrupted_bake_leaves_the_earlier_bake_as_it_was(plane, tmp_path):
    """SIGINT and SIGTERM at points through a --overwrite bake (load, rays, AO, writing): each
    run either finished (exit 0, the new bake complete and nothing of the old one) or wrote
    nothing (the shell's exit code, one line, the earlier bake byte for byte)."""
    out = tmp_path / "out"
    t0 = time.perf_counter()
    first = subprocess.run(_bake(plane, out, "--maps", "normal,height,ao", "--ao-rays", "16", "-q"),
                           capture_output=True, text=True)
    full = time.perf_counter() - t0
    assert first.returncode == 0, first.stderr
    (out / "mine.txt").write_text("not bakery's")  # a file bakery did not write is never touched
    before = _listing(out)
    again = _bake(plane, out, "--maps", "normal,ao", "--ao-rays", "16", "--overwrite", "-q")
    seen = set()
    for frac, sig in [(0.05, signal.SIGINT), (0.25, signal.SIGTERM), (0.45, signal.SIGINT), (0.65, signal.SIGTERM),
                      (0.85, signal.SIGINT), (0.97, signal.SIGTERM)]:
        code, _, err = _interrupt(again, frac * full, sig)
        assert not any(n.startswith(PARTIAL) for n in os.listdir(out))
        if code == 0:  # it finished before the signal: the new bake, all of it
            seen.add("finished")
            assert sorted(os.listdir(out)) == ["ao.png", "mine.txt", "normal.png", "report.json"]
            break
        seen.add("interrupted")
        assert code == 128 + sig, err
        assert err.strip().splitlines() == ["bakery: interrupted; nothing written"], err
        assert _listing(out) == before
    assert "interrupted" in seen


def test_an_interrupted_first_bake_leaves_no_folder(plane, tmp_path):
    for after, sig in [(0.2, signal.SIGINT), (1.0, signal.SIGTERM)]:
        out = tmp_path / f"out{after}"
        code, _, err = _interrupt(_bake(plane, out, "--maps", "normal,height,ao", "--ao-rays", "64"), after, sig)
        assert code == 128 + sig and err.strip().splitlines() == ["bakery: interrupted; nothing written"], err
        assert not out.exists()


def test_an_interrupt_during_the_commit_finishes_it():
    """A signal while the files are moved into place waits for the last one: the bake is then
    complete, and says so."""
    import tempfile

    from bakery.interrupts import Interrupted, clear, install
    from bakery.io.staging import Staging

    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    install()
    try:
        with tempfile.TemporaryDirectory() as d:
            finals = [os.path.join(d, n) for n in ("a.png", "b.exr", "report.json")]
            real = os.replace
            calls = []

            def replace_then_signal(a, b):
                real(a, b)
                calls.append(b)
                if len(calls) == 1:
                    os.kill(os.getpid(), signal.SIGINT)

            with pytest.raises(Interrupted) as info:
                with Staging(d) as stage:
                    for f in finals:
                        open(stage.path(f), "w").write(os.path.basename(f))
                    os.replace = replace_then_signal
                    try:
                        stage.commit(finals, report=finals[-1])
                    finally:
                        os.replace = real
            assert info.value.completed and sorted(os.listdir(d)) == ["a.png", "b.exr", "report.json"]
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        clear()


def test_overwrite_replaces_the_bake_not_just_its_files(plane, tmp_path):
    out = tmp_path / "out"
    r = subprocess.run(_bake(plane, out, "--maps", "normal,height,ao", "--ao-rays", "4", "--res", "64", "--preview",
                             "--mips", "-q"), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert {"ao.png", "height.exr", "preview.png", "preview.json", "normal_mip1.png"} <= set(os.listdir(out))
    (out / "notes.txt").write_text("mine")
    r = subprocess.run(_bake(plane, out, "--maps", "normal", "--res", "64", "--overwrite", "-q"), capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(out)) == ["normal.png", "notes.txt", "report.json"]
    report = json.loads((out / "report.json").read_text())
    assert sorted(report["outputs"].values()) == ["normal.png", "report.json"]
    # another bake's files (another --name) in the same folder are its own
    r = subprocess.run(_bake(plane, out, "--maps", "height", "--res", "64", "--name", "b", "-q"), capture_output=True,
                       text=True)
    assert r.returncode == 0
    r = subprocess.run(_bake(plane, out, "--maps", "normal,height", "--res", "64", "--overwrite", "-q"),
                       capture_output=True, text=True)
    assert sorted(os.listdir(out)) == ["b_height.exr", "b_report.json", "height.exr", "normal.png", "notes.txt",
                                       "report.json"]


MANIFEST = """
[defaults]
res = 512
maps = "normal,height,ao"
ao-rays = 64
front = 0.1
rear = 0.1
low = "low.obj"
"""


def _manifest(folder, plane, n, name="m"):
    text = MANIFEST + "".join(f'\n[[asset]]\nname = "a{i}"\nhigh = "high.ply"\n' for i in range(n))
    for f in ("high.ply", "low.obj"):
        if not (folder / f).exists():
            os.symlink(plane / f, folder / f)
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


def _bakes_running(parent_marker):
    r = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True)
    return [ln for ln in r.stdout.splitlines() if "cli bake" in ln and parent_marker in ln]


def test_ctrl_c_stops_a_batch_keeps_what_finished_and_writes_nothing_else(plane, tmp_path):
    manifest = _manifest(tmp_path, plane, 4)
    t0 = time.perf_counter()
    r = subprocess.run(BAKERY + ["batch", str(manifest), "-j", "2", "-q"], capture_output=True, text=True, timeout=300)
    full = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr
    shutil.rmtree(tmp_path / "out")  # (that run only timed the batch)
    for frac, sig in [(0.1, signal.SIGINT), (0.6, signal.SIGINT), (0.6, signal.SIGTERM)]:
        shutil.rmtree(tmp_path / "out", ignore_errors=True)
        code, out, err = _interrupt(BAKERY + ["batch", str(manifest), "-j", "2"], frac * full, sig,
                                    group=sig == signal.SIGINT)  # Ctrl-C: the terminal signals every process
        assert code == 128 + sig, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("bakery: interrupted:"), err
        assert "Traceback" not in err + out
        summary = json.loads((tmp_path / "m.batch.json").read_text())
        for asset in summary["assets"]:
            folder = tmp_path / "out" / asset["name"]
            assert asset["status"] in ("baked", "up to date", "interrupted", "not started")
            if asset["status"] in ("baked", "up to date"):
                assert {"normal.png", "height.exr", "ao.png", "report.json"} <= set(os.listdir(folder))
            # unwritten by this run: no staging folder, and a report only with every file it lists
            # (an earlier run's whole bake)
            assert not folder.exists() or not any(n.startswith(PARTIAL) for n in os.listdir(folder))
            if (folder / "report.json").exists():
                listed = json.loads((folder / "report.json").read_text())["outputs"].values()
                assert all((folder / n).exists() for n in listed)
            else:
                assert not folder.exists() or os.listdir(folder) == [], os.listdir(folder)
        time.sleep(0.5)
        assert not _bakes_running(str(tmp_path)), "a bake went on after its batch stopped"
    r = subprocess.run(BAKERY + ["batch", str(manifest), "-j", "2", "-q"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0
    statuses = [a["status"] for a in json.loads((tmp_path / "m.batch.json").read_text())["assets"]]
    assert set(statuses) <= {"baked", "up to date"} and "baked" in statuses


def test_a_second_batch_keeps_the_warnings_and_manifests_have_their_own_summaries(plane, tmp_path):
    (tmp_path / "nonormals.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
    small = {"res = 512": "res = 64", '"normal,height,ao"': '"normal"'}
    m1 = _manifest(tmp_path, plane, 1, "one")
    m2 = _manifest(tmp_path, plane, 1, "two")
    for m, more in ((m1, {'low = "low.obj"': 'low = "nonormals.obj"'}), (m2, {'name = "a0"': 'name = "b0"'})):
        text = m.read_text()
        for a, b in (small | more).items():
            text = text.replace(a, b)
        m.write_text(text)
    for m in (m1, m2):
        r = subprocess.run(BAKERY + ["batch", str(m), "-j", "1", "-q"], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    first = json.loads((tmp_path / "one.batch.json").read_text())["assets"][0]
    assert first["status"] == "baked" and any("no normals" in w for w in first["warnings"])
    assert (tmp_path / "two.batch.json").exists()
    r = subprocess.run(BAKERY + ["batch", str(m1), "-j", "1"], capture_output=True, text=True, timeout=300)
    again = json.loads((tmp_path / "one.batch.json").read_text())["assets"][0]
    assert again["status"] == "up to date" and again["warnings"] == first["warnings"]
    assert "| a0 | up to date | 0.0 | 1 |" in r.stdout and "a0: warning: low mesh has no normals" in r.stderr
