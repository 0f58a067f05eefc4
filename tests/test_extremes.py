"""Numerical stability: tiny and huge scales, far-from-origin coordinates, degenerate and
sliver triangles, zero-area UVs, grazing rays."""

import dataclasses

import numpy as np
import pytest

from bakery.config import BakeOptions
from bakery.mesh import Mesh
from bakery.pipeline import bake_meshes
from bakery.scenes import HeightField, heightfield_high, unit_quad
from conftest import angle_deg


def transformed(mesh, scale, offset):
    return dataclasses.replace(mesh, vertices=mesh.vertices * scale + offset)


@pytest.fixture(scope="module")
def reference():
    high, low = heightfield_high(128), unit_quad()
    r = bake_meshes(high, low, BakeOptions(width=64, height=64, front=(5, True), rear=(5, True)))
    return high, low, r


@pytest.mark.parametrize("scale,offset", [(1e-4, 0.0), (1e4, 0.0), (1.0, 1e6), (1e-3, -3e4), (1e3, 2.5e7)],
                         ids=["tiny", "huge", "far", "tiny-far", "huge-far"])
def test_scale_and_offset_invariance(reference, scale, offset):
    high, low, ref = reference
    r = bake_meshes(transformed(high, scale, offset), transformed(low, scale, offset),
                    BakeOptions(width=64, height=64, front=(5, True), rear=(5, True)))
    assert np.isfinite(r.normal).all() and np.isfinite(r.height).all()
    assert r.report["counts"]["misses"] == 0
    assert angle_deg(r.normal, ref.normal).max() < 0.01
    assert np.abs(r.height / scale - ref.height).max() < 1e-5


def test_degenerate_and_sliver_low_triangles():
    """A low with a zero-area triangle, a sliver and a zero-UV-area triangle bakes finite maps and counts them."""
    q = unit_quad()
    v = np.vstack([q.vertices, [[0.2, 0.2, 0], [0.2, 0.2, 0], [0.9, 0.9, 0], [0.1, 0.1, 0], [0.9, 0.9000001, 0]]])
    uv = np.vstack([q.uv, [[0.2, 0.2], [0.2, 0.2], [0.9, 0.9], [0.1, 0.1], [0.5, 0.5]]])
    uv[-1] = [0.5, 0.5]
    extra = np.array([[4, 5, 6], [7, 6, 8], [4, 4, 4]])
    n = np.tile([0.0, 0, 1], (len(v), 1))
    low = Mesh(vertices=v, faces=np.vstack([q.faces, extra]), normals=n, uv=uv)
    r = bake_meshes(heightfield_high(64), low, BakeOptions(width=32, height=32, front=(0.1, False), rear=(0.1, False)))
    assert np.isfinite(r.normal).all() and np.isfinite(r.height).all()
    assert r.report["counts"]["degenerate_low_triangles"] >= 2
    assert np.allclose(np.linalg.norm(r.normal, axis=2), 1.0, atol=1e-5)


def test_zero_area_uv_everywhere_fails_cleanly():
    from bakery.errors import BakeryError

    q = unit_quad()
    low = dataclasses.replace(q, uv=np.full_like(q.uv, 0.5))
    with pytest.raises(BakeryError, match="cover no texel"):
        bake_meshes(heightfield_high(16), low, BakeOptions(width=16, height=16))


@pytest.mark.parametrize("slope_deg", [45.0, 75.0, 85.0])
def test_grazing_rays_on_a_steep_plane(slope_deg):
    """The high is a plane tilted by up to 85 degrees from the low: rays meet it at grazing angles."""
    g = np.tan(np.radians(slope_deg))
    n = 64
    x = np.linspace(0, 1, n + 1)
    X, Y = np.meshgrid(x, x)
    # keep heights within +-0.5 by folding the tilt into a saw of small period
    period = 0.5 / g
    Z = g * (np.mod(X, period) - period / 2)
    v = np.stack([X.ravel(), Y.ravel(), Z.ravel()], 1)
    high_full = heightfield_high(n)
    normal = np.tile([-np.sin(np.radians(slope_deg)), 0, np.cos(np.radians(slope_deg))], (len(v), 1))
    high = Mesh(vertices=v, faces=high_full.faces, normals=normal)
    r = bake_meshes(high, unit_quad(), BakeOptions(width=32, height=32, front=(1.0, False), rear=(1.0, False)))
    assert np.isfinite(r.normal).all()
    # most texels see the tilted face; the saw's cliffs are a few texel columns
    err = angle_deg(r.normal, normal[0])
    assert np.median(err) < 0.01


def test_back_facing_shell_does_not_hide_the_surface_behind_it():
    """Outward rays first meet a sheet facing away from the low, then the real surface."""
    n = 16
    back = heightfield_high(n)
    v_back = back.vertices.copy()
    v_back[:, 2] = 0.01
    tilt = np.array([0.1, 0.0, 1.0]) / np.linalg.norm([0.1, 0.0, 1.0])
    v_front = back.vertices.copy()
    v_front[:, 2] = 0.03 - 0.1 * (v_front[:, 0] - 0.5)  # z = 0.03 - 0.1 (x - 0.5): normal ~ (0.1, 0, 1)
    faces = np.vstack([back.faces[:, ::-1], back.faces + len(v_back)])  # the first sheet faces -z
    normals = np.vstack([np.tile([0.0, 0, -1], (len(v_back), 1)), np.tile(tilt, (len(v_front), 1))])
    high = Mesh(vertices=np.vstack([v_back, v_front]), faces=faces, normals=normals)
    r = bake_meshes(high, unit_quad(), BakeOptions(width=16, height=16, front=(0.1, False), rear=(0.1, False)))
    assert angle_deg(r.normal, tilt).max() < 0.01
    assert r.report["counts"]["backface_hits"] == 0
    assert np.allclose(r.height, 0.03 - 0.1 * ((np.arange(16) + 0.5) / 16 - 0.5)[None, :], atol=1e-6)


def test_8k_wide_map():
    """An 8192-texel dimension (a strip, to stay quick) bakes finite and fully covered."""
    r = bake_meshes(heightfield_high(64), unit_quad(), BakeOptions(width=8192, height=4, front=(0.1, False),
                                                                   rear=(0.1, False)))
    assert r.normal.shape == (4, 8192, 3) and np.isfinite(r.normal).all()
    assert r.report["counts"]["texels"] == 8192 * 4 and r.report["counts"]["misses"] == 0


@pytest.mark.parametrize("scale,offset", [(1e-4, 0.0), (1e4, 0.0), (1.0, 1e5), (1e3, 2.5e7)],
                         ids=["tiny", "huge", "far", "huge-far"])
def test_hard_edges_cages_and_parts_at_any_scale_and_place(scale, offset):
    """Smooth rays, a cage and matched parts give the unit-scale maps anywhere (float64 until
    each part's scene is recentred and scaled on its own box)."""
    from bakery.config import RayNormals
    from bakery.scenes import RoundedBox, hard_cube, join_parts, two_parts

    move = lambda m: dataclasses.replace(m, vertices=m.vertices * scale + offset)  # noqa: E731
    high, low = RoundedBox().mesh(16, 6), hard_cube()
    cage = dataclasses.replace(low, vertices=low.vertices + 0.1 * np.sign(low.vertices) / np.sqrt(3))
    highs, lows = two_parts()
    cases = [(high, low, None, dict(front=(0.1, False), rear=(0.3, False), ray_normals=RayNormals.SMOOTH)),
             (high, low, cage, dict(rear=(0.3, False))),
             (join_parts(highs), join_parts(lows), None, dict(front=(0.3, False), rear=(0.3, False)))]
    for h, lo, c, kw in cases:
        ref = bake_meshes(h, lo, BakeOptions(width=48, height=48, **kw), cage=c)
        kw = kw | {k: (v[0] * scale, False) for k, v in kw.items() if k in ("front", "rear")}
        r = bake_meshes(move(h), move(lo), BakeOptions(width=48, height=48, **kw), cage=None if c is None else move(c))
        assert np.isfinite(r.normal).all() and np.isfinite(r.height).all()
        assert r.report["counts"]["misses"] == ref.report["counts"]["misses"]
        assert angle_deg(r.normal[r.hit], ref.normal[r.hit]).mean() < 0.01
        assert np.abs(r.height / scale - ref.height).max() < 1e-4
