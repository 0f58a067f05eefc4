"""Numerical stability: tiny and huge scales, far-from-origin coordinates, degenerate and
sliver triangles, zero-area UVs, grazing rays."""

import dataclasses

import numpy as np
import pytest
from conftest import angle_deg

from bakery.config import BakeOptions
from bakery.mesh import Mesh
from bakery.pipeline import bake_meshes
from bakery.scenes import HeightField, heightfield_high, unit_quad


def transformed(mesh, scale, offset):
    return dataclasses.replace(mesh, vertices=mesh.vertices * scale + offset)


@pytest.fixture(scope="module")
def reference():
    high, low = heightfield_high(128), unit_quad()
    r = bake_meshes(high, low, BakeOptions(width=64, height=64, front=(5, True), rear=(5, True)))
    return high, low, r


@pytest.mark.parametrize("scale,offset", [(1e-4, 0.0), (1e4, 0.0), (1.0, 1e5), (1.0, 1e6), (1e-3, -3e4), (1e3, 2.5e7)],
                         ids=["tiny", "huge", "1e5", "far", "tiny-far", "huge-far"])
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


# -- distances: coincident meshes, a high out of reach ---------------------------------------------

def test_coincident_high_and_low():
    """The high is the low itself: every ray hits at distance 0, the map is flat, heights 0."""
    from bakery.scenes import uv_sphere

    low = uv_sphere(24, 12)
    r = bake_meshes(low, low, BakeOptions(width=64, height=32, padding=0))
    assert r.report["counts"]["misses"] == 0
    n = r.normal[r.hit]
    # flat within the interpolation of the low's own normals against its face normals
    assert angle_deg(n, [0.0, 0.0, 1.0]).max() < 1.0 and angle_deg(n, [0.0, 0.0, 1.0]).mean() < 0.3
    assert np.abs(r.height[r.hit]).max() < 1e-6


def _lifted(dz):
    high = heightfield_high(64)
    v = high.vertices.copy()
    v[:, 2] += dz(v)
    return Mesh(vertices=v, faces=high.faces, normals=high.normals)


def _flag(message, name):
    import re

    return float(re.search(rf"--{name} ([0-9.eE+-]+)", message).group(1))


def test_high_entirely_out_of_reach_names_the_distances_that_reach_it():
    from bakery.errors import BakeryError

    high = _lifted(lambda v: np.full(len(v), 0.5))
    opts = dict(width=32, height=32, front=(0.05, False), rear=(0.05, False))
    with pytest.raises(BakeryError) as exc:
        bake_meshes(high, unit_quad(), BakeOptions(**opts))
    msg = str(exc.value)
    assert "no ray hit" in msg and "\n" not in msg
    front, rear = _flag(msg, "front"), _flag(msg, "rear")
    assert 0.5 < front < 1.0 and rear == 0.05
    r = bake_meshes(high, unit_quad(), BakeOptions(**opts | dict(front=(front, False))))
    assert r.report["counts"]["misses"] == 0


def test_mostly_missed_chart_is_one_line_and_strict_makes_it_an_error():
    from bakery.errors import BakeryError

    # two thirds of the high sunk 0.3 below the low; rays search 0.05 each way
    high = _lifted(lambda v: np.where(v[:, 0] > 0.33, -0.3, 0.0))
    opts = dict(width=48, height=48, front=(0.05, False), rear=(0.05, False))
    r = bake_meshes(high, unit_quad(), BakeOptions(**opts))
    lines = [w for w in r.report["warnings"] if "mostly found no surface" in w]
    assert len(lines) == 1 and not any("filled from neighbours" in w for w in r.report["warnings"])
    assert "1 of 1 charts" in lines[0] and "worst 67%" in lines[0]
    rear = _flag(lines[0], "rear")
    assert 0.3 < rear < 0.5 and _flag(lines[0], "front") == 0.05
    with pytest.raises(BakeryError, match="mostly found no surface"):
        bake_meshes(high, unit_quad(), BakeOptions(**opts, strict=True))
    # the distances it names bake every texel
    fixed = bake_meshes(high, unit_quad(), BakeOptions(**opts | dict(rear=(rear, False)), strict=True))
    assert fixed.report["counts"]["misses"] == 0
    # a few missed texels are not a mostly-missed chart
    few = bake_meshes(_lifted(lambda v: np.where(v[:, 0] > 0.9, -0.3, 0.0)), unit_quad(), BakeOptions(**opts, strict=True))
    assert 0 < few.report["counts"]["miss_texels"] and not any("mostly" in w for w in few.report["warnings"])


# -- sizes ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("w,h", [(1, 1), (3, 5), (5, 3)])
def test_tiny_maps(w, h):
    field = HeightField()
    r = bake_meshes(heightfield_high(128), unit_quad(), BakeOptions(width=w, height=h, front=(0.1, False),
                                                                   rear=(0.1, False), mips=True))
    assert r.normal.shape == (h, w, 3) and r.hit.all()
    truth_n, truth_h = field.texel_truth(h, w)
    assert angle_deg(r.normal, truth_n).max() < 0.5
    assert np.abs(r.height - truth_h).max() < 1e-3


def test_one_triangle_high_and_low():
    tri = Mesh(vertices=np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), faces=np.array([[0, 1, 2]]),
               normals=np.tile([0.0, 0, 1], (3, 1)), uv=np.array([[0.0, 0], [1, 0], [0, 1]]))
    tilt = np.array([0.2, 0.1, 1.0]) / np.linalg.norm([0.2, 0.1, 1.0])
    high = Mesh(vertices=np.array([[-1.0, -1, 0.05], [3, -1, 0.05 - 0.8], [-1, 3, 0.05 - 0.4]]),
                faces=np.array([[0, 1, 2]]))
    r = bake_meshes(high, tri, BakeOptions(width=16, height=16, padding=0))
    assert r.hit.sum() == r.report["counts"]["texels"] > 100
    assert angle_deg(r.normal[r.hit], tilt).max() < 1e-3


@pytest.mark.parametrize("n", [1600, 3200], ids=["5M", "20M"])
def test_highs_of_millions_of_triangles(n):
    """2 n^2 triangles without normals (the high's smooth normals are computed): the map is the
    analytic field's to the resolution of the grid."""
    high = heightfield_high(n)
    high = Mesh(vertices=high.vertices, faces=high.faces)
    r = bake_meshes(high, unit_quad(), BakeOptions(width=64, height=64, front=(0.1, False), rear=(0.1, False)))
    del high
    truth_n, truth_h = HeightField().texel_truth(64, 64)
    assert r.report["counts"]["high_triangles"] == 2 * n * n and r.report["counts"]["misses"] == 0
    assert angle_deg(r.normal, truth_n).max() < 0.05
    assert np.abs(r.height - truth_h).max() < 1e-5


@pytest.mark.parametrize("scale,offset", [(1e-4, 0.0), (1e4, 0.0), (1.0, 1e5), (1e4, 1e5)],
                         ids=["tiny", "huge", "1e5", "huge-1e5"])
def test_light_maps_at_any_scale_and_place(scale, offset):
    """AO and thickness are ratios of distances: the same maps; a point light's irradiance
    falls as 1 / s^2 (light moved with the scene); a directional light's does not."""
    from bakery.config import MapKind
    from bakery.scenes import Slab, Trench, shadow_wall

    off = np.array([offset, -offset, 0.5 * offset])
    move = lambda m: dataclasses.replace(m, vertices=m.vertices * scale + off)  # noqa: E731
    trench, slab = Trench(1.0), Slab(0.2)
    light = np.array([0.0, 0.5, 0.6])
    cases = [(trench.high(), trench.low(), dict(maps=frozenset({MapKind.AO}), ao_distance=(1000.0, False))),
             (slab.high(), slab.low(), dict(maps=frozenset({MapKind.THICKNESS}), ao_distance=(0.5, False))),
             (*shadow_wall(0.3, 0.3), dict(maps=frozenset({MapKind.LIGHT}), lights=((*light, 2.0),))),
             (*shadow_wall(0.3, 0.3), dict(maps=frozenset({MapKind.LIGHT}), light_dirs=((0.3, 0.0, 1.0, 1.0),)))]
    for high, low, kw in cases:
        base = dict(width=32, height=32, front=(0.01, False), rear=(0.01, False), ao_rays=32)
        ref = bake_meshes(high, low, BakeOptions(**base, **kw))
        moved = base | {"front": (0.01 * scale, False), "rear": (0.01 * scale, False)}
        kw_m = dict(kw)
        if "ao_distance" in kw:
            kw_m["ao_distance"] = (kw["ao_distance"][0] * scale, False)
        if "lights" in kw:
            kw_m["lights"] = ((*(light * scale + off), 2.0),)
        r = bake_meshes(move(high), move(low), BakeOptions(**moved, **kw_m))
        (name,) = [m.value for m in kw["maps"]]
        a, b = ref.images[name], r.images[name]
        assert np.isfinite(b).all()
        if "lights" in kw:  # I cos / s^2
            assert np.abs(b * scale ** 2 - a).max() <= 1e-3 * a.max()
        elif "light_dirs" in kw:
            assert np.abs(b - a).max() < 1e-4 and a.max() > 0.5
        else:
            assert np.abs(a - b).mean() < 0.002 and np.abs(a - b).max() < 0.05


def test_8192_squared_map():
    """A full 8192^2 bake (67M texels, about 20 s and 2.7 GB): every texel hit, finite, and the
    analytic field's normals at a grid of texel centres."""
    high = heightfield_high(256)
    r = bake_meshes(high, unit_quad(), BakeOptions(width=8192, height=8192, front=(0.1, False), rear=(0.1, False),
                                                   padding=0))
    assert r.normal.shape == (8192, 8192, 3) and r.report["counts"]["misses"] == 0
    assert r.report["counts"]["texels"] == 8192 * 8192
    assert np.isfinite(r.normal).all() and np.isfinite(r.height).all()
    from bakery.conventions import texel_centers_uv

    rows = np.arange(3, 8192, 97)
    u, v = texel_centers_uv(8192, 8192)
    U, V = np.meshgrid(u[rows], v[rows])
    # the mesh's interpolated normals against the exact field: within the grid's resolution
    assert angle_deg(r.normal[np.ix_(rows, rows)], HeightField().normal(U, V)).max() < 0.05
