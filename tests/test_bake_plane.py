"""Known answers: a height field over a unit quad, baked and compared with its exact normals."""

import numpy as np
import pytest
from conftest import angle_deg

from bakery.config import BakeOptions
from bakery.conventions import texel_centers_uv
from bakery.pipeline import bake_meshes
from bakery.scenes import HeightField, unit_quad

FIELD = HeightField()


def _truth(res, mirror):
    """Exact tangent-space normals and heights at the texel centres."""
    return FIELD.texel_truth(res, res, mirror)


def _opts(res, **kw):
    return BakeOptions(width=res, height=res, front=(0.1, False), rear=(0.1, False), **kw)


@pytest.mark.parametrize("res", [512, 1024])
@pytest.mark.parametrize("mirror", [False, True], ids=["one-chart", "mirrored-left-half"])
def test_heightfield_accuracy(high_plane, res, mirror):
    r = bake_meshes(high_plane, unit_quad(mirror_left=mirror), _opts(res))
    n_true, h_true = _truth(res, mirror)
    err = angle_deg(r.normal, n_true)
    assert np.isfinite(r.normal).all() and np.isfinite(r.height).all()
    assert err.mean() <= 0.01, err.mean()
    assert np.percentile(err, 99) <= 0.03, np.percentile(err, 99)
    assert np.abs(r.height - h_true).max() <= 1e-4
    c = r.report["counts"]
    assert c["texels"] == res * res and c["misses"] == 0 and c["backface_hits"] == 0
    assert r.report["height"]["min"] < 0 < r.report["height"]["max"]


def test_mirrored_green_is_right_on_both_halves(high_plane):
    """Decoding the mirrored bake with its own frames gives the world normals on both charts."""
    from bakery.bake import encode as enc

    res = 256
    r = bake_meshes(high_plane, unit_quad(mirror_left=True), _opts(res))
    u, v = texel_centers_uv(res, res)
    U, V = np.meshgrid(u, v)
    X = np.where(U < 0.5, 0.5 - U, U)
    world = FIELD.normal(X, V).reshape(-1, 3)
    # the quad's frames: left T = -x, sign -1; right T = +x, sign +1; N = +z
    left = (U < 0.5).reshape(-1)
    T = np.where(left[:, None], [-1.0, 0, 0], [1.0, 0, 0])
    s = np.where(left, -1.0, 1.0)
    N = np.tile([0.0, 0, 1], (len(s), 1))
    dec = enc.decode(r.normal.reshape(-1, 3).astype(np.float64), N, T, s)
    err = angle_deg(dec, world)
    assert err[left].mean() < 0.01 and err[~left].mean() < 0.01
    # a decode that ignores the sign gets the left half's green wrong
    wrong = enc.decode(r.normal.reshape(-1, 3).astype(np.float64), N, T, np.ones_like(s))
    assert angle_deg(wrong, world)[left].mean() > 0.5


def test_supersampling_stays_accurate(high_plane):
    r = bake_meshes(high_plane, unit_quad(), _opts(128, supersample=3))
    n_true, _ = _truth(128, False)
    assert angle_deg(r.normal, n_true).mean() < 0.02
    assert r.report["counts"]["samples"] == 128 * 128 * 9


@pytest.mark.parametrize("shape", [(1, 1), (37, 5), (64, 32)])
def test_odd_sizes_are_finite(high_plane, shape):
    w, h = shape
    r = bake_meshes(high_plane, unit_quad(), BakeOptions(width=w, height=h, front=(0.1, False), rear=(0.1, False)))
    assert r.normal.shape == (h, w, 3) and r.height.shape == (h, w)
    assert np.isfinite(r.normal).all() and np.isfinite(r.height).all()
    assert r.report["counts"]["texels"] == w * h
