#!/usr/bin/env python3
"""High normals smoothed by angle: why --high-smooth-angle defaults to 40 degrees.

For highs of both kinds, the angles between neighbouring faces: organic highs (sculpt-like
displaced spheres, Keenan Crane's spot subdivided) must stay smooth at the default, so none of
their edges may be split; hard-surface highs (boxes, wedges, a cylinder, a bevelled box) must
split at their creases of 45 and 90 degrees. Prints, per high, the largest angle between the
faces of any edge on the organic ones, the crease angles on the hard ones, the edges split at
the default, and the time smoothing by angle takes against plain smoothing.

Run by hand: python samples/bench_normals.py
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))


def _highs():
    import trimesh

    from bakery.mesh import Mesh, load_mesh
    from bakery.scenes import BumpySphere, RoundedBox, cube_sphere, displaced_sphere

    def mesh(tm):
        return Mesh(vertices=np.asarray(tm.vertices, float), faces=np.asarray(tm.faces, np.int64))

    out = {}
    out["demo sphere (noise-displaced)"] = ("organic", displaced_sphere())
    d, f = cube_sphere(96)
    out["bumpy sphere"] = ("organic", BumpySphere().mesh(d, f))
    spot = load_mesh(os.path.join(HERE, "..", "tests", "data", "spot_triangulated.obj"))
    welded = trimesh.Trimesh(spot.vertices, spot.faces)  # positions welded across the UV seams
    v, f = trimesh.remesh.subdivide_loop(welded.vertices, welded.faces, iterations=2)
    out["spot, Loop-subdivided twice"] = ("organic", Mesh(vertices=v, faces=f))
    out["spot itself (5,856 triangles)"] = ("organic, coarse", spot)
    out["box"] = ("hard", mesh(trimesh.creation.box()))
    out["cylinder, 64 sides"] = ("hard", mesh(trimesh.creation.cylinder(radius=1, height=2, sections=64)))
    wedge = trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [0, 1, 1]],
                            faces=[[0, 2, 1], [1, 2, 3], [0, 1, 4], [2, 5, 3], [0, 4, 2], [2, 4, 5], [1, 3, 4],
                                   [3, 5, 4]])
    wedge.fix_normals()
    out["45-degree wedge"] = ("hard", mesh(wedge))
    rb = RoundedBox((1.0, 1.0, 1.0), 0.2).mesh(n_flat=24, n_bevel=2)
    out["box with a coarse 2-segment bevel"] = ("hard", rb)
    return out


def main() -> None:
    from bakery.bake.normals import DEFAULT_ANGLE, angle_normals, crease_edges
    from bakery.mesh import face_normals, smooth_vertex_normals

    print(f"| high | kind | triangles | largest face angle at an edge (deg) | edges split at 30 | edges split at "
          f"{DEFAULT_ANGLE:g} (default) | by angle s | plain s |")
    print("|---|---|---|---|---|---|---|---|")
    for name, (kind, m) in _highs().items():
        pairs, _, sharp = crease_edges(m, DEFAULT_ANGLE)
        n, _ = face_normals(m.vertices, m.faces)
        ang = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[pairs[:, 0]], n[pairs[:, 1]]), -1, 1)))
        t0 = time.perf_counter()
        angle_normals(m, DEFAULT_ANGLE)
        t1 = time.perf_counter()
        smooth_vertex_normals(m.vertices, m.faces)
        t2 = time.perf_counter()
        print(f"| {name} | {kind} | {m.n_faces:,} | {ang.max():.1f} | {int((ang > 30).sum()):,} | "
              f"{int(sharp.sum()):,} of {len(sharp):,} | "
              f"{t1 - t0:.3f} | {t2 - t1:.3f} |")


if __name__ == "__main__":
    main()
