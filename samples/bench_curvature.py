#!/usr/bin/env python3
"""Curvature estimators against closed forms: why bakery's curvature map uses its own estimate.

On highs of 200k+ triangles whose mean curvature is known everywhere (spheres of radius 0.5
and 2: H = 1/r; a cylinder: 1/(2r); a torus R = 1, r = 0.6: H = (R + 2 r cos w) / (2 r (R + r cos
w)), changing sign on its inner side; the rounded box: 0 on its flat faces), the mean relative
error where |H| > 0.1 / r, the vertices whose sign is wrong, the largest |H| on flat faces, and
the time, for:

- bakery's per-triangle shape operator fitted to the change of the shading normals
  (bakery.bake.curvature, with the mesh's normals as a high file would store them, and with
  angle-weighted normals computed from the positions, as for a high without normals);
- pymeshlab's `compute_scalar_by_discrete_curvature_per_vertex` (Mean Curvature: the cotangent
  formula) and `compute_curvature_principal_directions_per_vertex` (Quadric Fitting, Taubin
  approximation), per vertex, on the welded mesh (its seams joined).

Per-triangle figures are compared at each triangle's centroid, per-vertex ones at the vertices.

Run by hand: python samples/bench_curvature.py
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))


def _surfaces():
    from bakery.scenes import RoundedBox, Torus, sphere, tube

    torus = Torus(1.0, 0.6)

    def torus_h(p):
        return torus.mean_curvature_at(p)

    box = RoundedBox((1.0, 1.0, 1.0), 0.2)

    def box_h(p):
        beyond = (np.abs(p) > 0.8 + 1e-9).sum(axis=1)
        return np.where(beyond <= 1, 0.0, np.where(beyond == 2, 1 / 0.4, 1 / 0.2))

    return [
        ("sphere r 0.5", sphere(0.5, 140), lambda p: np.full(len(p), 2.0), 0.5),
        ("sphere r 2", sphere(2.0, 140), lambda p: np.full(len(p), 0.5), 2.0),
        ("cylinder r 0.7", tube(0.7, 2.0, nu=1000, nv=100), lambda p: np.full(len(p), 1 / 1.4), 0.7),
        ("torus R 1, r 0.6", torus.mesh(500, 250), torus_h, 0.6),
        ("rounded box r 0.2", box.mesh(64, 24), box_h, 0.2),
    ]


def _pymeshlab(mesh, method):
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=mesh.vertices, face_matrix=mesh.faces.astype(np.int32),
                               v_normals_matrix=mesh.normals))
    if method == "cotangent":
        ms.compute_scalar_by_discrete_curvature_per_vertex(curvaturetype="Mean Curvature")
    else:
        ms.compute_curvature_principal_directions_per_vertex(method=method, curvcolormethod="Mean Curvature",
                                                             autoclean=False)
    m = ms.current_mesh()
    h = m.vertex_scalar_array()
    if len(h) != len(mesh.vertices):
        return None
    # pymeshlab's sign: positive for the sphere's outward normals or not; match the closed form
    return h


def main() -> None:
    from bakery.bake.curvature import mean_curvature
    from bakery.mesh import smooth_vertex_normals

    print("| surface | triangles | estimator | mean rel. error (|H| > 0.1/r) | wrong sign | max |H| on flat faces | s |")
    print("|---|---|---|---|---|---|---|")
    for name, mesh, truth_fn, r in _surfaces():
        centroids = mesh.vertices[mesh.faces].mean(axis=1)
        rows = []
        t0 = time.perf_counter()
        h = mean_curvature(mesh.vertices, mesh.faces, mesh.normals)
        rows.append(("bakery, file normals", h, truth_fn(centroids), time.perf_counter() - t0))
        # a high without normals: its seams welded (the grids duplicate them), normals computed
        from bakery.mesh import weld_positions

        v, inv = weld_positions(np.round(mesh.vertices, 12))
        f = inv[mesh.faces]
        t0 = time.perf_counter()
        h = mean_curvature(v, f, smooth_vertex_normals(v, f))
        rows.append(("bakery, computed normals", h, truth_fn(v[f].mean(axis=1)), time.perf_counter() - t0))
        from bakery.mesh import Mesh

        welded = Mesh(vertices=v, faces=f, normals=smooth_vertex_normals(v, f))
        for method, label in (("cotangent", "pymeshlab cotangent"), ("Quadric Fitting", "pymeshlab quadric fit"),
                              ("Taubin approximation", "pymeshlab Taubin")):
            t0 = time.perf_counter()
            try:
                h = _pymeshlab(welded, method)
            except Exception as exc:  # noqa: BLE001 - a filter this pymeshlab lacks
                print(f"| {name} | {mesh.n_faces:,} | {label} | failed: {exc} | | | |")
                continue
            if h is None:
                continue
            truth = truth_fn(welded.vertices)
            if np.dot(h, truth) < 0:  # pymeshlab's convention may be the opposite sign: compare its magnitude
                h = -h
            rows.append((label, h, truth, time.perf_counter() - t0))
        for label, h, truth, dt in rows:
            sel = np.abs(truth) > 0.1 / r
            rel = np.abs((h[sel] - truth[sel]) / truth[sel]).mean() if sel.any() else float("nan")
            wrong = int((np.sign(h) != np.sign(truth))[np.abs(truth) > 0.02].sum())
            flat = np.abs(h[truth == 0]).max() if (truth == 0).any() else float("nan")
            print(f"| {name} | {mesh.n_faces:,} | {label} | {rel:.2e} | {wrong} | {flat:.2e} | {dt:.2f} |")


if __name__ == "__main__":
    main()
