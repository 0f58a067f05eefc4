"""The sample batch: `make` bakes every asset; a broken asset fails alone."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
SAMPLES = os.path.join(HERE, "..", "samples")


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_batch_isolates_a_broken_asset(tmp_path):
    beside = os.path.join(os.path.dirname(sys.executable), "bakery")
    bakery = beside if os.path.exists(beside) else (shutil.which("bakery") or "")
    if not bakery:
        pytest.skip("the bakery command is not installed")
    args = ["make", "-k", "-C", SAMPLES, f"OUT={tmp_path}/out", f"ASSETS={tmp_path}/assets", "RES=64",
            f"PYTHON={sys.executable}", f"BAKERY={bakery}"]
    # assets first, then break one of them
    subprocess.run(args[:4] + [f"ASSETS={tmp_path}/assets", f"PYTHON={sys.executable}", f"{tmp_path}/assets/.stamp"],
                   check=True, capture_output=True)
    (tmp_path / "assets" / "plane" / "high.ply").write_bytes(b"not a mesh")
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode != 0
    assert "bakery: error:" in r.stderr and "plane" in r.stderr
    assert (tmp_path / "out" / "sphere" / "report.json").exists()
    assert (tmp_path / "out" / "spot" / "low.glb").exists()
    assert not (tmp_path / "out" / "plane").exists()


# -- bakery batch: manifests on Dask --------------------------------------------------------------------

import filecmp  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

MANIFEST = """
[defaults]
res = 48
front = 0.1
rear = 0.1
maps = "normal,height"

[[asset]]
name = "plain"
high = "a/high.ply"
low = "a/low.obj"

[[asset]]
name = "crate"
high = "b/high.ply"
low = "b/low.obj"
res = 32
prefix = true
maps = "normal,height,bump"

[[asset]]
name = "made"
high = "c/high.ply"
ratio = 0.05
"""


def _bakery_exe() -> list[str]:
    return [sys.executable, "-m", "cli"]


def _scenes(root):
    from bakery.scenes import write_plane_scene

    for name, n in (("a", 24), ("b", 32), ("c", 16)):
        (root / name).mkdir(parents=True, exist_ok=True)
        write_plane_scene(root / name, n)
    (root / "manifest.toml").write_text(MANIFEST)
    return root / "manifest.toml"


def _batch(manifest, *extra, check=True):
    r = subprocess.run(_bakery_exe() + ["batch", str(manifest), *extra], capture_output=True, text=True, timeout=300)
    if check:
        assert r.returncode == 0, r.stderr
    return r, json.loads((manifest.parent / (manifest.stem + ".batch.json")).read_text())


def _files(folder):
    return sorted(p.relative_to(folder) for p in folder.rglob("*") if p.is_file() and not p.name.endswith("report.json"))


def _same_tree(a, b):
    fa, fb = _files(a), _files(b)
    assert fa == fb and fa
    for rel in fa:
        assert filecmp.cmp(a / rel, b / rel, shallow=False), rel


def _dask_exe():
    exe = os.path.join(os.path.dirname(sys.executable), "dask")
    return [exe] if os.path.exists(exe) else [sys.executable, "-m", "dask"]


def test_batch_on_a_real_scheduler_equals_local_cluster_and_plain_bakes(tmp_path):
    """A Dask scheduler and two workers started as separate processes (as Dask documents), the
    manifest baked through them, on a LocalCluster, and as three plain `bakery bake` runs: the
    same bytes in every output file."""
    manifest = _scenes(tmp_path / "remote")
    sched_file = tmp_path / "scheduler.json"
    env = dict(os.environ, DASK_LOGGING__DISTRIBUTED="error")
    procs = [subprocess.Popen(_dask_exe() + ["scheduler", "--scheduler-file", str(sched_file), "--port", "0",
                                             "--no-dashboard", "--host", "127.0.0.1"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    try:
        deadline = time.time() + 60
        while not sched_file.exists() and time.time() < deadline:
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen(_dask_exe() + ["worker", address, "--nworkers", "1", "--nthreads", "1",
                                                         "--no-dashboard"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        from distributed import Client

        with Client(address, timeout=60) as c:
            c.wait_for_workers(2, timeout=60)
        r, remote = _batch(manifest, "--scheduler", address)
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
    assert remote["counts"]["baked"] == 3 and remote["scheduler"] == address
    local_manifest = _scenes(tmp_path / "local")
    _, local = _batch(local_manifest, "-j", "2")
    assert local["counts"]["baked"] == 3
    for name in ("plain", "crate", "made"):
        _same_tree(tmp_path / "remote" / "out" / name, tmp_path / "local" / "out" / name)
    # three plain bakes with the same settings
    plain = tmp_path / "plain"
    _scenes(plain)
    common = ["--front", "0.1", "--rear", "0.1", "--quiet"]
    for args in (["bake", plain / "a/high.ply", "--low", plain / "a/low.obj", "-o", plain / "out/plain", "--res", "48",
                  "--maps", "normal,height"],
                 ["bake", plain / "b/high.ply", "--low", plain / "b/low.obj", "-o", plain / "out/crate", "--res", "32",
                  "--maps", "normal,height,bump", "--name", "crate"],
                 ["bake", plain / "c/high.ply", "-o", plain / "out/made", "--res", "48", "--maps", "normal,height",
                  "--ratio", "0.05"]):
        subprocess.run(_bakery_exe() + [str(a) for a in args] + common, check=True, capture_output=True)
    for name in ("plain", "crate", "made"):
        _same_tree(tmp_path / "remote" / "out" / name, plain / "out" / name)
    assert sorted(os.listdir(tmp_path / "remote" / "out" / "crate")) == [
        "crate_bump.png", "crate_height.exr", "crate_normal.png", "crate_report.json"]
    assert sorted(os.listdir(tmp_path / "remote" / "out" / "made")) == [
        "height.exr", "low.glb", "low.mtl", "low.obj", "normal.png", "report.json"]


def test_a_broken_asset_fails_alone_and_reruns_bake_only_what_changed(tmp_path):
    manifest = _scenes(tmp_path)
    (tmp_path / "b" / "high.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 9\nend_header\n")
    r, first = _batch(manifest, "-j", "2", check=False)
    assert r.returncode == 1
    status = {a["name"]: a for a in first["assets"]}
    assert status["plain"]["status"] == status["made"]["status"] == "baked"
    assert status["crate"]["status"] == "failed" and "b/high.ply" in status["crate"]["error"]
    assert not (tmp_path / "out" / "crate").exists()
    # the others are correct: the plane's normals against the analytic field
    from bakery.bake.verify import angle_deg
    from bakery.conventions import decode_normal
    from bakery.io.imageio import read_image
    from bakery.scenes import HeightField

    n = decode_normal(read_image(tmp_path / "out" / "plain" / "normal.png")[0])
    truth, _ = HeightField().texel_truth(48, 48)
    assert angle_deg(n / np.linalg.norm(n, axis=-1, keepdims=True), truth).mean() < 0.5
    # again, still broken: nothing bakes (the others are up to date), the broken one fails again
    r, again = _batch(manifest, check=False)
    assert r.returncode == 1
    assert [a["status"] for a in again["assets"]] == ["up to date", "failed", "up to date"]
    # mended: only it bakes; then nothing; then touching one input rebakes only that asset
    from bakery.scenes import write_plane_scene

    write_plane_scene(tmp_path / "b", 32)
    _, second = _batch(manifest, "-j", "2")
    assert [a["status"] for a in second["assets"]] == ["up to date", "baked", "up to date"]
    _, third = _batch(manifest)
    assert [a["status"] for a in third["assets"]] == ["up to date"] * 3
    before = (tmp_path / "out" / "made" / "normal.png").stat().st_mtime_ns
    os.utime(tmp_path / "c" / "high.ply")
    _, fourth = _batch(manifest)
    assert [a["status"] for a in fourth["assets"]] == ["up to date", "up to date", "baked"]
    assert (tmp_path / "out" / "made" / "normal.png").stat().st_mtime_ns > before
    # the report records the key and the conventions
    rep = json.loads((tmp_path / "out" / "plain" / "report.json").read_text())
    assert len(rep["batch"]["key"]) == 64 and rep["conventions"]["normal_green"].startswith("+Y")


def test_manifest_errors_name_the_file_and_key(tmp_path):
    manifest = _scenes(tmp_path)
    manifest.write_text(MANIFEST.replace("res = 32", "resolution = 32"))
    r = subprocess.run(_bakery_exe() + ["batch", str(manifest)], capture_output=True, text=True)
    assert r.returncode == 2 and "unknown key 'resolution'" in r.stderr and "manifest.toml" in r.stderr
    manifest.write_text(MANIFEST.replace('name = "made"', 'name = "plain"'))
    r = subprocess.run(_bakery_exe() + ["batch", str(manifest)], capture_output=True, text=True)
    assert r.returncode == 2 and "used twice" in r.stderr


def test_stop_on_error_starts_no_new_asset(tmp_path):
    manifest = _scenes(tmp_path)
    (tmp_path / "a" / "high.ply").write_bytes(b"garbage")
    r, res = _batch(manifest, "-j", "1", "--stop-on-error", check=False)
    assert r.returncode == 1
    assert [a["status"] for a in res["assets"]] == ["failed", "not started", "not started"]


@pytest.mark.skipif(shutil.which("node") is None or shutil.which("npm") is None, reason="needs node and npm")
def test_low_glb_from_every_path_passes_the_khronos_validator(tmp_path):
    """low.glb of a given low, a generated low (both orders) and a batch, through the Khronos glTF
    Validator (npm gltf-validator): no errors, no warnings."""
    manifest = _scenes(tmp_path)
    _batch(manifest, "-j", "2")
    glbs = [tmp_path / "out" / "made" / "low.glb"]
    for order in ("simplify-first", "uv-first"):
        subprocess.run(_bakery_exe() + ["bake", str(tmp_path / "c" / "high.ply"), "-o", str(tmp_path / order),
                                        "--res", "64", "--order", order, "--ratio", "0.05", "--quiet"], check=True)
        glbs.append(tmp_path / order / "low.glb")
    low_no_uv = tmp_path / "nouv.obj"
    low_no_uv.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n")
    subprocess.run(_bakery_exe() + ["bake", str(tmp_path / "a" / "high.ply"), "--low", str(low_no_uv), "-o",
                                    str(tmp_path / "unwrapped"), "--res", "64", "--front", "0.1", "--rear", "0.1",
                                    "--quiet"], check=True, capture_output=True)
    glbs.append(tmp_path / "unwrapped" / "low.glb")
    # a low that carries occlusion, emissive and metallic-roughness textures from a material high
    (tmp_path / "mat").mkdir()
    (tmp_path / "mat" / "high.obj").write_text(
        "mtllib high.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0.2\nv 0 1 0.2\nvn 0 -0.196 0.98\nusemtl Lamp\n"
        "f 1//1 2//1 3//1\nf 1//1 3//1 4//1\n")
    (tmp_path / "mat" / "high.mtl").write_text("newmtl Lamp\nKd 0.5 0.5 0.5\nKe 1 0.8 0.2\nPr 0.4\nPm 0.9\n")
    subprocess.run(_bakery_exe() + ["bake", str(tmp_path / "mat" / "high.obj"), "-o", str(tmp_path / "full"), "--res",
                                    "64", "--faces", "4", "--maps", "normal,ao,emissive,roughness,metallic,color",
                                    "--ao-rays", "4", "--quiet"], check=True, capture_output=True)
    glbs.append(tmp_path / "full" / "low.glb")
    from tests.gltf_validator import validate

    results = validate(glbs)
    for res in results:
        assert res["e"] == 0 and res["w"] == 0, res


@pytest.mark.parametrize("sig,words", [("SEGV", "SIGSEGV"), ("KILL", "out of memory")])
def test_a_bake_process_that_dies_is_one_failed_asset(tmp_path, monkeypatch, sig, words):
    """A native crash or the kernel's out-of-memory kill ends the asset's own process: the task
    reports it (the worker, and the other assets, go on)."""
    from bakery.batch import runner as batch

    fake = tmp_path / "python"
    fake.write_text(f"#!/bin/sh\nkill -{sig} $$\n")
    fake.chmod(0o755)
    monkeypatch.setattr(sys, "executable", str(fake))
    r = batch.run_asset("x", ["high.ply", "-o", str(tmp_path / "o")], str(tmp_path / "o" / "report.json"), "k")
    assert r["status"] == "failed" and words in r["error"] and not (tmp_path / "o").exists()


def test_the_sample_manifest_bakes_the_makefile_assets(tmp_path):
    """samples/batch.toml (the Makefile's `batch` style) bakes the same three assets."""
    subprocess.run([sys.executable, os.path.join(SAMPLES, "make_assets.py"), str(tmp_path / "assets")], check=True,
                   capture_output=True)
    text = open(os.path.join(SAMPLES, "batch.toml")).read()
    assert "res = 1024" in text
    (tmp_path / "batch.toml").write_text(text.replace("res = 1024", "res = 64"))
    _, res = _batch(tmp_path / "batch.toml", "-j", "2")
    assert [a["status"] for a in res["assets"]] == ["baked"] * 3
    assert (tmp_path / "out" / "spot" / "low.glb").exists() and (tmp_path / "out" / "plane" / "bump.png").exists()


def test_a_slow_cluster_shutdown_prints_nothing_after_the_batch():
    """A cluster that outlives its close timeout leaves an unawaited TimeoutError on the event
    loop; asyncio logs it when it is collected, which would land after a batch's last line."""
    code = ("import asyncio, gc, logging\n"
            "logging.basicConfig(format='%(name)s: %(message)s')\n"
            "from bakery.batch.runner import run\n"
            "run([])\n"
            "loop = asyncio.new_event_loop()\n"
            "f = loop.create_future()\n"
            "f.set_exception(TimeoutError('Timeout'))\n"
            "del f\n"
            "gc.collect()\n"
            "print('done')\n")
    env = {k: v for k, v in os.environ.items() if not k.startswith("DASK_LOGGING")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0 and r.stdout == "done\n", r.stderr
    assert r.stderr == "", r.stderr
