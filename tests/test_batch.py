"""The sample batch: `make` bakes every asset; a broken asset fails alone."""

import os
import shutil
import subprocess
import sys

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
