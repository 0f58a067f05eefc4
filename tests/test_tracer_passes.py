"""The light-map tracer's passes over a task's paths (bakery.lightmap.kernels): what one makes for
all the paths at once, in SIMD lanes, is what the same arithmetic makes a path at a time."""

import numpy as np
import pytest
from numba import njit

from bakery.lightmap import kernels as K


@njit(cache=True)
def _bounces_both(act, vertex, F, I):
    """Each path's bounce direction by _cosine a path at a time (in act's order), and by _bounces
    across all of them."""
    n = len(act)
    one = np.empty((3, n))
    for q in range(n):
        p = act[q]
        if vertex == 0:
            u1, u2 = F[p, K._U], F[p, K._U + 1]
        else:
            u1, u2 = K._halves(np.uint64(I[p, K._ST]), 3 * vertex)
        one[0, q], one[1, q], one[2, q] = K._cosine(F[p, K._N], F[p, K._N + 1], F[p, K._N + 2], u1, u2)
    BD = np.full((3, n), np.nan)
    K._bounces(act, n, vertex, F, I, np.zeros((K._LANE_ROWS, n)), BD)
    return one, BD


@pytest.mark.parametrize("vertex", [0, 3])
def test_bounces_made_across_the_paths_are_the_bounces_made_one_at_a_time(vertex):
    """The bounce directions of 1,001 paths (normals anywhere, the poles too; at the first
    vertex the texel's numbers, deeper the path's stream), made in one pass across them: the
    directions _cosine makes for each path to the bit, unit, in the normal's hemisphere,
    cosine-weighted (mean cosine 2/3)."""
    rng = np.random.default_rng(4)
    n = 1001
    F = rng.random((n, K._FLOATS))
    N = rng.normal(size=(n, 3))
    N[:4] = [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0, -1, 0]]
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    F[:, K._N:K._N + 3] = N
    I = rng.integers(0, 2 ** 62, (n, K._INTS))
    act = rng.permutation(n)
    one, many = _bounces_both(act, vertex, F, I)
    assert np.array_equal(one, many)
    assert np.allclose(np.linalg.norm(many, axis=0), 1.0, atol=1e-6)
    cos = np.einsum("ij,ji->i", N[act], many)
    assert cos.min() >= -1e-7
    assert abs(cos.mean() - 2 / 3) < 0.02
