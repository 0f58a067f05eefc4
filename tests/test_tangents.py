"""MikkTSpace tangents against Blender's (the reference implementation)."""

import os

import numpy as np
import pytest
from conftest import DATA, angle_deg

from bakery.bake.tangents import mesh_tangents, mikktspace
from bakery.mesh import load_mesh

ORACLES = ["NormalTangentTest", "xatlas_sphere_low", "spot_triangulated"]


@pytest.mark.parametrize("name", ORACLES)
def test_matches_blender(name):
    d = np.load(os.path.join(DATA, f"{name}.mikktspace.npz"))
    r = mikktspace(d["corner_position"], d["corner_normal"], d["corner_uv"])
    ang = angle_deg(r.tangent, d["corner_tangent"])
    assert (ang < 0.1).mean() >= 0.999, f"only {(ang < 0.1).mean():.4%} of corners within 0.1 deg"
    assert np.array_equal(r.sign, d["corner_sign"]), f"{int((r.sign != d['corner_sign']).sum())} signs differ"
    assert np.isfinite(r.tangent).all()


def test_mirrored_charts_present():
    # the fixture exercises mirrored UVs: some corners must have sign -1
    d = np.load(os.path.join(DATA, "xatlas_sphere_low.mikktspace.npz"))
    assert (d["corner_sign"] < 0).sum() == 243


def test_loaded_obj_matches_blender():
    """The same tangents from the OBJ file as bakery loads it (split vertices, file normals)."""
    m = load_mesh(os.path.join(DATA, "xatlas_sphere_low.obj"))
    d = np.load(os.path.join(DATA, "xatlas_sphere_low.mikktspace.npz"))
    assert np.allclose(m.vertices[m.faces], d["corner_position"], atol=1e-6)
    r = mesh_tangents(m)
    ang = angle_deg(r.tangent, d["corner_tangent"])
    assert (ang < 0.1).mean() >= 0.999
    assert np.array_equal(r.sign, d["corner_sign"])


def test_order_independent():
    """Shuffling the triangles shuffles the frames and nothing else."""
    d = np.load(os.path.join(DATA, "spot_triangulated.mikktspace.npz"))
    perm = np.random.default_rng(1).permutation(len(d["corner_position"]))
    a = mikktspace(d["corner_position"], d["corner_normal"], d["corner_uv"])
    b = mikktspace(d["corner_position"][perm], d["corner_normal"][perm], d["corner_uv"][perm])
    assert np.allclose(a.tangent[perm], b.tangent, atol=1e-12)
    assert np.array_equal(a.sign[perm], b.sign)


def test_degenerate_input_is_finite_and_counted():
    """Zero-area UV and repeated-vertex triangles give unit, finite tangents and are counted."""
    P = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]],      # good
                  [[1, 0, 0], [1, 1, 0], [0, 1, 0]],      # good, shares an edge
                  [[0, 0, 0], [0, 0, 0], [0, 1, 0]],      # repeated vertex
                  [[2, 0, 0], [3, 0, 0], [2, 1, 0]]], float)  # zero UV area
    N = np.tile([0.0, 0, 1], (4, 3, 1))
    UV = np.array([[[0, 0], [1, 0], [0, 1]], [[1, 0], [1, 1], [0, 1]], [[0, 0], [0, 0], [0, 1]],
                   [[.5, .5], [.5, .5], [.5, .5]]], float)
    r = mikktspace(P, N, UV)
    assert np.isfinite(r.tangent).all()
    assert np.allclose(np.linalg.norm(r.tangent, axis=2), 1.0)
    assert r.degenerate_triangles == 2
    # the good pair gets T = +x, sign +1 (u along x, v along y)
    assert np.allclose(r.tangent[:2], [1, 0, 0], atol=1e-12)
    assert (r.sign[:2] == 1).all()


def test_corner_groups_match_scipy_components():
    # the numpy component labelling behind the corner groups, against scipy's, on random
    # graphs and on a long shuffled path (the worst case for propagation)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from bakery.bake.tangents import _fan_components

    rng = np.random.default_rng(3)
    cases = [(rng.integers(0, 5000, 4000), rng.integers(0, 5000, 4000), 5000)]
    p = rng.permutation(20000)
    cases.append((p[:-1], p[1:], 20000))
    cases.append((np.zeros(0, np.int64), np.zeros(0, np.int64), 7))
    for src, dst, n in cases:
        ours = _fan_components(n, src, dst)
        _, ref = connected_components(coo_matrix((np.ones(len(src)), (src, dst)), shape=(n, n)), directed=False)
        # the same partition: a one-to-one map between the two labellings
        pairs = np.unique(np.stack([ours, ref], axis=1), axis=0)
        assert len(pairs) == len(np.unique(ours)) == len(np.unique(ref))
        assert (ours <= np.arange(n)).all()
