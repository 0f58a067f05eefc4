"""Property-based tests (hypothesis): invariants that hold for any input, not just the scenes
we thought of. Each draws its inputs; hypothesis shrinks any failure to a minimal example."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import angle_deg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bakery.bake.tangents import mesh_tangents
from bakery.config import BakeOptions
from bakery.conventions import Convention, decode_normal, encode_normal, texel_centers_uv, uv_to_pixel
from bakery.mesh import Mesh, smooth_vertex_normals
from bakery.pipeline import bake_meshes
from bakery.scenes import grid, heightfield_high, unit_quad

FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])

unit = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def unit_vectors(draw, hemisphere=False):
    v = np.array([draw(unit), draw(unit), draw(unit)])
    if np.linalg.norm(v) < 1e-3:
        v = np.array([0.0, 0.0, 1.0])
    v /= np.linalg.norm(v)
    if hemisphere:
        v[2] = abs(v[2])
    return v


@st.composite
def rotations(draw):
    q = np.array([draw(unit) for _ in range(4)])
    if np.linalg.norm(q) < 1e-3:
        q = np.array([1.0, 0, 0, 0])
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


# -- tangent frames ---------------------------------------------------------------------------------

@FAST
@given(a=st.floats(0.2, 3.0), b=st.floats(-1.0, 1.0), c=st.floats(-1.0, 1.0), d=st.floats(0.2, 3.0),
       flip=st.booleans(), bump=st.floats(0.0, 0.3), seed=st.integers(0, 2 ** 16))
def test_tangent_frames_are_unit_orthogonal_and_signed_by_the_uv_orientation(a, b, c, d, flip, bump, seed):
    """Any bumpy sheet with an affine UV map (mirrored or not): unit tangents orthogonal to the
    vertex normals, signs +-1, and the sign is the orientation of the UV map."""
    xy, faces = grid(6)
    rng = np.random.default_rng(seed)
    z = bump * rng.standard_normal(len(xy)) * 0.1
    v = np.column_stack([xy, z])
    A = np.array([[a, b], [c, d]]) * (np.array([[-1.0], [1.0]]) if flip else 1.0)
    if abs(np.linalg.det(A)) < 0.05:
        A = np.diag([a, d])
    uv = xy @ A.T
    n = smooth_vertex_normals(v, faces)
    frames = mesh_tangents(Mesh(vertices=v, faces=faces, normals=n, uv=uv))
    T, N = frames.tangent, n[faces]
    assert set(np.unique(frames.sign)) <= {-1.0, 1.0}
    assert np.allclose(np.linalg.norm(T, axis=2), 1.0, atol=1e-9)
    assert np.abs(np.einsum("fck,fck->fc", T, N)).max() < 1e-6
    assert np.all(frames.sign == np.sign(np.linalg.det(A)))


# -- encoding ---------------------------------------------------------------------------------------

@FAST
@given(n=unit_vectors(), convention=st.sampled_from(list(Convention)), bits=st.sampled_from([8, 16]))
def test_encode_decode_round_trip(n, convention, bits):
    c = encode_normal(n[None], convention)
    assert np.all((c >= 0) & (c <= 1))
    q = np.round(c.astype(np.float64) * (2 ** bits - 1)) / (2 ** bits - 1)  # what the file holds
    back = decode_normal(q, convention)[0]
    # one half step of quantization per component, seen as an angle
    bound = np.degrees(np.sqrt(3) / (2 ** bits - 1)) + 1e-6
    assert angle_deg(back, n) <= bound
    if convention is Convention.DX:
        assert np.isclose(c[0, 1], 1 - encode_normal(n[None])[0, 1], atol=1e-6)


# -- texel centres ----------------------------------------------------------------------------------

@FAST
@given(h=st.integers(1, 16384), w=st.integers(1, 16384), fi=st.floats(0, 1, exclude_max=True),
       fj=st.floats(0, 1, exclude_max=True))
def test_texel_centres_are_half_integers_of_their_own_texel(h, w, fi, fj):
    """Row i, column j: its centre's UV maps back to pixel (j + 0.5, i + 0.5); v grows upward."""
    i, j = int(fi * h), int(fj * w)
    u, v = texel_centers_uv(h, w)
    p = uv_to_pixel(np.array([u[j], v[i]]), h, w)
    assert np.allclose(p, [j + 0.5, i + 0.5], atol=1e-9 * max(h, w))
    assert np.all(np.diff(v) < 0) and np.all(np.diff(u) > 0)


# -- the map of a transformed scene ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def reference_bake():
    high, low = heightfield_high(48), unit_quad()
    opts = BakeOptions(width=24, height=24, front=(0.1, False), rear=(0.1, False), padding=0)
    return high, low, bake_meshes(high, low, opts)


@SLOW
@given(R=rotations(), log_scale=st.floats(-3, 3), offset=st.tuples(*[st.floats(-1e5, 1e5)] * 3))
def test_tangent_space_maps_do_not_see_rigid_motion_or_scale(reference_bake, R, log_scale, offset):
    """Rotate, scale and move high and low together: the tangent-space map is unchanged and the
    heights scale with the scene."""
    high, low, ref = reference_bake
    s = 10.0 ** log_scale
    t = np.asarray(offset)
    move = lambda m: dataclasses.replace(m, vertices=(m.vertices @ R.T) * s + t,  # noqa: E731
                                         normals=m.normals @ R.T)
    r = bake_meshes(move(high), move(low), BakeOptions(width=24, height=24, front=(0.1 * s, False),
                                                       rear=(0.1 * s, False), padding=0))
    assert np.isfinite(r.normal).all() and r.report["counts"]["misses"] == 0
    assert angle_deg(r.normal, ref.normal).mean() < 0.01
    assert np.abs(r.height / s - ref.height).max() < 2e-5
