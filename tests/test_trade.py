"""The speed/accuracy trade: the trade scene's exact truth, `bakery bench --quick`, and the
--quality presets."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from bakery.bake.verify import angle_deg
from bakery.config import BakeOptions
from bakery.pipeline import bake_meshes
from bakery.presets import PRESETS
from bakery.scenes import TradeScene, write_plane_scene
from cli.main import cli


@pytest.fixture(scope="module")
def trade():
    return TradeScene()


def test_the_truth_is_the_footprint_average(trade):
    """Exact footprint means against dense midpoint sampling of the surface itself (whose own
    error falls only as 1/S across the creases: a few hundredths of a degree at S = 1000)."""
    n, h = trade.truth(64, 64)
    (x, gx), (y, hy) = zip(trade.breaks, trade.values)

    def surface(px, py):
        kx = np.clip(np.searchsorted(x, px, side="right") - 1, 0, len(x) - 2)
        ky = np.clip(np.searchsorted(y, py, side="right") - 1, 0, len(y) - 2)
        sx, sy = np.diff(gx)[kx] / np.diff(x)[kx], np.diff(hy)[ky] / np.diff(y)[ky]
        nn = np.stack([-sx, -sy, np.ones_like(sx)], -1)
        return np.interp(px, x, gx) + np.interp(py, y, hy), nn / np.linalg.norm(nn, axis=-1, keepdims=True)

    S = 1000
    for i, j in [(0, 0), (7, 21), (63, 63)]:
        u = (j + (np.arange(S) + 0.5) / S) / 64
        v = 1 - (i + (np.arange(S) + 0.5) / S) / 64
        U, V = np.meshgrid(u, v)
        z, nn = surface(U.ravel(), V.ravel())
        assert angle_deg(nn.mean(axis=0), n[i, j]) < 0.08
        assert abs(z.mean() - h[i, j]) < 1e-7
    # the detail is finer than a texel: texel-centre samples are far from the truth at 256
    # (tiny footprints at the 256 texel centres stand for point samples)
    assert angle_deg(trade.truth(256, 256)[0], trade.truth(4096, 4096)[0][8::16, 8::16]).mean() > 20


def test_supersampling_converges_to_the_truth(trade):
    high, low = trade.high(), trade.low()
    truth, th = trade.truth(64, 64)
    errs, herrs = [], []
    for k in (1, 4, 16):
        r = bake_meshes(high, low, BakeOptions(width=64, height=64, supersample=k, front=(0.1, False),
                                               rear=(0.1, False), padding=0))
        errs.append(angle_deg(r.normal, truth).mean())
        herrs.append(np.abs(r.height - th).mean())
    assert errs[0] > 20 and errs[0] > 2 * errs[1] > 4 * errs[2]
    assert herrs[0] > 3 * herrs[1] > 9 * herrs[2]


def test_bench_quick_writes_the_table_and_marks_the_presets(tmp_path):
    r = CliRunner().invoke(cli, ["bench", "-o", str(tmp_path), "--quick"], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(open(tmp_path / "trade.csv")))
    knobs = {row["knob"] for row in rows}
    assert knobs == {"supersample", "mip_mode", "ray_normals", "ao_rays", "ratio_order"}
    for row in rows:
        assert float(row["time_s"]) > 0 and float(row["peak_mib"]) > 0
        assert any(row[k] != "" for k in ("normal_mean_deg", "ao_rms"))
    trade = {int(row["supersample"]): float(row["normal_mean_deg"]) for row in rows
             if row["knob"] == "supersample" and row["res"] == "256"}
    assert trade[1] > trade[2] > trade[4]
    ao = [float(row["ao_rms"]) for row in rows if row["knob"] == "ao_rays"]
    assert ao == sorted(ao, reverse=True)
    hard = {row["ray_normals"]: float(row["normal_mean_deg"]) for row in rows if row["knob"] == "ray_normals"}
    assert hard["smooth"] < hard["low"] / 10
    marked = " ".join(row["presets"] for row in rows)
    assert all(name in marked for name in PRESETS)
    pytest.importorskip("matplotlib")
    assert (tmp_path / "trade.png").stat().st_size > 10_000


@pytest.fixture(scope="module")
def plane(tmp_path_factory):
    d = tmp_path_factory.mktemp("plane")
    return write_plane_scene(d, 32)


def _settings(tmp_path, *args):
    out = tmp_path / "out"
    r = CliRunner().invoke(cli, ["bake", *map(str, args), "-o", str(out), "--res", "16", "--quiet", "--overwrite"],
                           catch_exceptions=False)
    assert r.exit_code == 0, r.output
    return json.loads((out / "report.json").read_text())["settings"]


def test_quality_presets_set_the_knobs_and_flags_override(plane, tmp_path):
    high, low = plane
    base = ["--low", low, "--front", "0.1", "--rear", "0.1", "--maps", "normal,height,ao"]
    s = _settings(tmp_path, high, *base, "--quality", "production")
    assert s["supersample"] == PRESETS["production"]["supersample"] and s["ao_rays"] == PRESETS["production"]["ao_rays"]
    q = s["quality"]
    assert q["preset"] == "production" and q["set"]["supersample"] == 4 and q["overridden"] == []
    assert "ratio" not in q["set"]  # a given low: the low knobs do not apply
    s = _settings(tmp_path, high, *base, "--quality", "production", "--supersample", "2")
    assert s["supersample"] == 2 and s["ao_rays"] == PRESETS["production"]["ao_rays"]
    assert "supersample" not in s["quality"]["set"] and s["quality"]["overridden"] == ["supersample"]
    s = _settings(tmp_path, high, *base)
    assert "quality" not in s and s["supersample"] == 1
    # a generated low: ratio and order come from the preset unless --faces / --ratio / --order are given
    s = _settings(tmp_path, high, "--quality", "production")
    assert s["low"]["ratio"] == PRESETS["production"]["ratio"] and s["low"]["order"] == "uv-first"
    assert s["quality"]["set"]["order"] == "uv-first"
    s = _settings(tmp_path, high, "--quality", "production", "--faces", "200")
    assert s["low"]["faces"] == 200 and "ratio" not in s["quality"]["set"] and "ratio" in s["quality"]["overridden"]
