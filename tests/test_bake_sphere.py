"""A curved case: a coarse xatlas-unwrapped sphere over a dense analytically displaced sphere.

The truth is independent of the baker's ray code: for each texel, the ray along the low
normal is intersected with the analytic surface by bisection, and the surface normal there is
the analytic gradient. Decoding the baked map with the low's own MikkTSpace frames must
reproduce it far better than a flat map does.
"""

import os

import numpy as np
import pytest
import trimesh

from bakery import bake as enc
from bakery.config import BakeOptions
from bakery.mesh import Mesh, load_mesh, with_normals
from bakery.pipeline import _interp, bake_meshes
from bakery.tangents import mesh_tangents
from bakery.texels import iter_tiles
from conftest import DATA, angle_deg

AMP = 0.03


def radius(d):
    """Radius of the high surface along unit directions d (n, 3)."""
    return 1.0 + AMP * np.sin(3 * d[:, 0] + 0.5) * np.sin(2 * d[:, 1]) * np.cos(2.5 * d[:, 2])


def implicit(x):
    """g(x) = |x| - r(x/|x|): zero on the high surface, growing outward."""
    length = np.linalg.norm(x, axis=1)
    return length - radius(x / length[:, None])


def gradient(x, h=1e-6):
    g = np.stack([(implicit(x + h * e) - implicit(x - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    return g / np.linalg.norm(g, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def high_sphere():
    ico = trimesh.creation.icosphere(subdivisions=7)
    d = np.asarray(ico.vertices, dtype=np.float64)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    v = d * radius(d)[:, None]
    return Mesh(vertices=v, faces=np.asarray(ico.faces, dtype=np.int64), normals=gradient(v), name="displaced")


def test_round_trip_on_curved_low(high_sphere):
    low, _ = with_normals(load_mesh(os.path.join(DATA, "xatlas_sphere_low.obj")))
    res = 256
    r = bake_meshes(high_sphere, low, BakeOptions(width=res, height=res, front=(0.1, False), rear=(0.1, False)))
    assert r.report["counts"]["misses"] == 0
    frames = mesh_tangents(low)
    # every texel centre of the low: position, normal, tangent, sign
    tiles = list(iter_tiles(low.uv[low.faces], res, res))
    texel = np.concatenate([t.texel for t in tiles])
    face = np.concatenate([t.face for t in tiles])
    bary = np.concatenate([t.bary for t in tiles])
    P = _interp(low.vertices[low.faces], face, bary)
    N = _interp(low.normals[low.faces], face, bary)
    T = _interp(frames.tangent, face, bary)
    s = np.where(_interp(frames.sign[:, :, None], face, bary)[:, 0] >= 0, 1.0, -1.0)
    d = N / np.linalg.norm(N, axis=1, keepdims=True)
    # bisection on g(P + t d) over t in [-0.1, 0.1]
    lo, hi = np.full(len(P), -0.1), np.full(len(P), 0.1)
    assert (implicit(P + lo[:, None] * d) < 0).all() and (implicit(P + hi[:, None] * d) > 0).all()
    for _ in range(60):
        mid = (lo + hi) / 2
        out = implicit(P + mid[:, None] * d) > 0
        hi, lo = np.where(out, mid, hi), np.where(out, lo, mid)
    hit = P + ((lo + hi) / 2)[:, None] * d
    truth = gradient(hit)
    baked = enc.decode(r.normal.reshape(-1, 3)[texel].astype(np.float64), N, T, s)
    flat = enc.decode(np.tile([0.0, 0.0, 1.0], (len(N), 1)), N, T, s)
    err_baked = angle_deg(baked, truth)
    err_flat = angle_deg(flat, truth)
    # heights: the bisection distance
    h_err = np.abs(r.height.reshape(-1)[texel] - (lo + hi) / 2)
    print(f"curved round trip: baked mean {err_baked.mean():.4f} p99 {np.percentile(err_baked, 99):.4f} deg, "
          f"flat mean {err_flat.mean():.3f} deg, height err max {h_err.max():.2e}")
    assert err_flat.mean() > 1.0
    assert err_baked.mean() < 0.05 * err_flat.mean()
    assert np.percentile(err_baked, 99) < 0.5
    assert h_err.max() < 1e-3
