"""Highs of millions of triangles: the preparation of the high (welding, smooth normals) must
scale, and stay exactly what the small-mesh formulas give."""

from __future__ import annotations

import numpy as np

from bakery import mesh
from bakery.scenes import heightfield_high


def _same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    pairs = np.unique(np.stack([a, b], 1), axis=0)
    return len(pairs) == len(np.unique(a)) == len(np.unique(b))


def test_weld_labels_group_exactly_the_equal_positions():
    rng = np.random.default_rng(1)
    # float32 values widened to float64 (low 29 mantissa bits zero: a weak hash collides on these)
    grid = heightfield_high(300).vertices.astype(np.float32).astype(np.float64)
    v = np.concatenate([grid, grid[rng.integers(0, len(grid), 5000)], -0.0 * grid[:50], np.zeros((3, 3))])
    v = v[rng.permutation(len(v))]
    labels = mesh.weld_labels(v)
    assert labels.min() == 0 and labels.max() == len(np.unique(labels)) - 1
    assert _same_partition(labels, mesh.weld_positions(v)[1])


def test_weld_labels_survive_hash_collisions(monkeypatch):
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 1, 0.5]], float)
    monkeypatch.setattr(mesh, "mix64", lambda z: z * np.uint64(0))  # everything collides
    labels = mesh.weld_labels(v)
    assert labels[0] == labels[2] and len({labels[0], labels[1], labels[3]}) == 3


def test_chunked_smooth_normals_equal_the_direct_formula():
    high = heightfield_high(64)
    v, f = high.vertices, high.faces
    # a seam of split vertices: the right half's vertices duplicated
    dup = np.arange(len(v))[v[:, 0] >= 0.5]
    remap = np.arange(len(v))
    remap[dup] = len(v) + np.arange(len(dup))
    right = v[f].mean(axis=1)[:, 0] > 0.5
    f2 = np.where(right[:, None], remap[f], f)
    v2 = np.concatenate([v, v[dup]])
    fast = mesh.smooth_vertex_normals(v2, f2, chunk=1000, piece=300)
    # direct: weld by rows, arccos angles, one np.add.at
    _, weld = mesh.weld_positions(v2)
    fn, _ = mesh.face_normals(v2, f2)
    tri = v2[f2]
    e1, e2 = np.roll(tri, -1, 1) - tri, np.roll(tri, 1, 1) - tri
    cos = np.einsum("fck,fck->fc", e1, e2) / (np.linalg.norm(e1, axis=2) * np.linalg.norm(e2, axis=2))
    acc = np.zeros((weld.max() + 1, 3))
    np.add.at(acc, weld[f2].reshape(-1), (np.arccos(np.clip(cos, -1, 1))[:, :, None] * fn[:, None]).reshape(-1, 3))
    direct = acc[weld] / np.linalg.norm(acc[weld], axis=1, keepdims=True)
    assert np.abs(fast - direct).max() < 1e-12
    # no seam: the duplicated vertices get the same normal as their originals
    assert np.abs(fast[len(v):] - fast[dup]).max() == 0


def test_row_labels_of_float32_rows_and_their_collisions(monkeypatch):
    """MikkTSpace's weld: rows of 8 float32 (position, normal, UV), bit-equal rows one label
    (-0.0 = 0.0), whatever the hash does."""
    rng = np.random.default_rng(3)
    base = rng.normal(size=(400, 8)).astype(np.float32)
    rows = np.concatenate([base, base[rng.integers(0, 400, 300)], np.zeros((2, 8), np.float32),
                           -np.zeros((2, 8), np.float32)])
    rows[-5, 3] = np.nextafter(rows[-5, 3], np.float32(1))  # one bit apart: its own label
    exact = np.unique((rows + np.float32(0)).view(np.dtype((np.void, 32))).reshape(-1), return_inverse=True)[1]
    labels = mesh.row_labels(rows)
    assert _same_partition(labels, exact.reshape(-1))
    assert labels.max() == len(np.unique(exact)) - 1
    monkeypatch.setattr(mesh, "mix64", lambda z: z * np.uint64(0))  # everything collides
    assert _same_partition(mesh.row_labels(rows), exact.reshape(-1))
