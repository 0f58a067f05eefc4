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
from conftest import DATA, angle_deg

from bakery.bake.verify import decode_map, flat_map, texel_frames
from bakery.config import BakeOptions
from bakery.mesh import load_mesh, with_normals
from bakery.pipeline import bake_meshes
from bakery.scenes import BumpySphere

SURFACE = BumpySphere()


@pytest.fixture(scope="module")
def high_sphere():
    ico = trimesh.creation.icosphere(subdivisions=7)
    d = np.asarray(ico.vertices, dtype=np.float64)
    return SURFACE.mesh(d / np.linalg.norm(d, axis=1, keepdims=True), ico.faces)


def test_round_trip_on_curved_low(high_sphere):
    low, _ = with_normals(load_mesh(os.path.join(DATA, "xatlas_sphere_low.obj")))
    res = 256
    r = bake_meshes(high_sphere, low, BakeOptions(width=res, height=res, front=(0.1, False), rear=(0.1, False)))
    assert r.report["counts"]["misses"] == 0
    fr = texel_frames(low, res, res)
    t = SURFACE.intersect(fr.position, fr.normal, reach=0.1)
    truth = SURFACE.normal(fr.position + t[:, None] * fr.normal)
    err_baked = angle_deg(decode_map(fr, r.normal), truth)
    err_flat = angle_deg(flat_map(fr), truth)
    h_err = np.abs(r.height.reshape(-1)[fr.texel] - t)
    print(f"curved round trip: baked mean {err_baked.mean():.4f} p99 {np.percentile(err_baked, 99):.4f} deg, "
          f"flat mean {err_flat.mean():.3f} deg, height err max {h_err.max():.2e}")
    assert err_flat.mean() > 1.0
    assert err_baked.mean() < 0.05 * err_flat.mean()
    assert np.percentile(err_baked, 99) < 0.5
    assert h_err.max() < 1e-3
