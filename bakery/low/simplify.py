"""Simplification: mesh repair, quadric decimation (fast-simplification, or pymeshlab's
UV-preserving edge collapse).
"""

from __future__ import annotations

import dataclasses
import logging
import os

import numpy as np

from bakery.errors import BakeryError
from bakery.mesh import Mesh, face_normals, smooth_vertex_normals, weld_positions

log = logging.getLogger(__name__)


def repair(mesh: Mesh) -> tuple[Mesh, dict]:
    """Weld duplicate vertices, drop degenerate and duplicate faces and unreferenced vertices.

    For decimation only: attributes (normals, UVs) are dropped. Returns the repaired mesh and
    counts of what was changed.
    """
    unique, inverse = weld_positions(mesh.vertices)
    f = inverse[mesh.faces]
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
    _, area = face_normals(unique, f)
    zero = ~repeated & ~(area > 0)
    keep = ~repeated & ~zero
    f = f[keep]
    # duplicate faces: the same three vertices in any order
    key = np.sort(f, axis=1)
    _, first = np.unique(key, axis=0, return_index=True)
    dup = len(f) - len(first)
    f = f[np.sort(first)]
    used = np.zeros(len(unique), bool)
    used[f.reshape(-1)] = True
    remap = np.cumsum(used) - 1
    # edges shared by more than two faces, and open (boundary) edges: reported, not changed
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, per_edge = np.unique(edges, axis=0, return_counts=True) if len(edges) else (None, np.zeros(0))
    counts = {
        "non_manifold_edges": int((per_edge > 2).sum()),
        "boundary_edges": int((per_edge == 1).sum()),
        "merged_vertices": int(len(mesh.vertices) - len(unique)),
        "dropped_degenerate_faces": int(repeated.sum() + zero.sum()),
        "dropped_duplicate_faces": int(dup),
        "dropped_unreferenced_vertices": int((~used).sum()),
    }
    if len(f) == 0:
        raise BakeryError(f"{mesh.name}: no usable triangles after repair")
    return Mesh(vertices=unique[used], faces=remap[f].astype(np.int64), name=mesh.name), counts


def components(mesh: Mesh) -> int:
    """Number of connected parts (by shared vertices)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    f = mesh.faces
    n = len(mesh.vertices)
    a = np.concatenate([f[:, 0], f[:, 1]])
    b = np.concatenate([f[:, 1], f[:, 2]])
    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    used = np.zeros(n, bool)
    used[f.reshape(-1)] = True
    _, label = connected_components(g, directed=False)
    return int(len(np.unique(label[used])))


def target_faces(n_faces: int, faces: int | None, ratio: float | None) -> int:
    """The requested face count: --faces N, or --ratio R of the high, default 2% (at least 12)."""
    if faces is not None:
        return int(faces)
    r = 0.02 if ratio is None else float(ratio)
    return max(12, int(round(n_faces * r)))


def simplify_fast(mesh: Mesh, target: int) -> Mesh:
    """Quadric decimation with fast-simplification; returns positions, faces and smooth normals."""
    import fast_simplification

    if target >= mesh.n_faces:
        v, f = mesh.vertices, mesh.faces
    else:
        v, f = fast_simplification.simplify(mesh.vertices.astype(np.float64), mesh.faces.astype(np.int64),
                                            target_count=int(target))
        if len(f) > 1.1 * target:
            # fast-simplification stalls on some meshes (long thin triangles it may not flip):
            # pymeshlab's quadric collapse finishes the job
            import pymeshlab

            ms = pymeshlab.MeshSet()
            ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(v, dtype=np.float64),
                                       face_matrix=np.asarray(f, dtype=np.int32)))
            ms.apply_filter("meshing_decimation_quadric_edge_collapse", targetfacenum=int(target),
                            preservenormal=True, optimalplacement=True, planarquadric=True)
            out = ms.current_mesh()
            v, f = out.vertex_matrix(), out.face_matrix()
    low, _ = repair(Mesh(vertices=np.asarray(v, dtype=np.float64), faces=np.asarray(f, dtype=np.int64), name="low"))
    return dataclasses.replace(low, normals=smooth_vertex_normals(low.vertices, low.faces))


def simplify_with_uv(mesh: Mesh, target: int) -> Mesh:
    """UV-preserving quadric edge collapse (pymeshlab), for a mesh whose charts are already cut.

    The mesh's UVs become pymeshlab wedge coordinates; collapses that would tear a chart
    boundary are penalized by the texture-aware quadric, and boundaries are preserved.
    Returns a mesh with vertices split at UV seams and smooth normals over welded positions.
    """
    import tempfile

    import pymeshlab

    # pymeshlab works on welded positions with per-wedge UVs; its quadric-with-texture filter
    # needs wedges bound to a texture, which (in pymeshlab 2025.7) only its OBJ loader sets up
    unique, inverse = weld_positions(mesh.vertices)
    f = inverse[mesh.faces]
    wedge = mesh.uv[mesh.faces].reshape(-1, 2)
    ms = pymeshlab.MeshSet()
    with tempfile.TemporaryDirectory(prefix="bakery-pml-") as tmp:
        obj = os.path.join(tmp, "in.obj")
        with open(os.path.join(tmp, "in.mtl"), "w") as fh:
            fh.write("newmtl charts\nmap_Kd charts.png\n")
        corner = np.arange(1, 3 * len(f) + 1).reshape(-1, 3)
        rows = np.stack([f[:, 0] + 1, corner[:, 0], f[:, 1] + 1, corner[:, 1], f[:, 2] + 1, corner[:, 2]], axis=1)
        with open(obj, "w") as fh:
            fh.write("mtllib in.mtl\nusemtl charts\n")
            np.savetxt(fh, unique, fmt="v %.17g %.17g %.17g")
            np.savetxt(fh, wedge, fmt="vt %.17g %.17g")
            np.savetxt(fh, rows, fmt="f %d/%d %d/%d %d/%d")
        ms.load_new_mesh(obj)
    ms.apply_filter("meshing_decimation_quadric_edge_collapse_with_texture", targetfacenum=int(target),
                    qualitythr=0.3, extratcoordw=1.0, preserveboundary=True, boundaryweight=1.0,
                    optimalplacement=True, preservenormal=True, planarquadric=False)
    out = ms.current_mesh()
    v = np.asarray(out.vertex_matrix(), dtype=np.float64)
    faces = np.asarray(out.face_matrix(), dtype=np.int64)
    wuv = np.asarray(out.wedge_tex_coord_matrix(), dtype=np.float64).reshape(-1, 3, 2)
    if len(faces) == 0:
        raise BakeryError("UV-preserving simplification produced no triangles")
    normals = smooth_vertex_normals(v, faces)
    # split vertices wherever the wedge UVs differ
    corner = faces.reshape(-1)
    key = np.concatenate([corner[:, None].astype(np.float64), wuv.reshape(-1, 2)], axis=1)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    vmap = corner[first]
    return Mesh(vertices=v[vmap], faces=inv.reshape(-1, 3).astype(np.int64), normals=normals[vmap],
                uv=wuv.reshape(-1, 2)[first], name="low")
