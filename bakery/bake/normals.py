"""The high's shading normals: smooth by angle (as Blender's auto smooth, 3ds Max's and Maya's
smoothing by angle do it), and the check for a high whose stored normals are one per face.

Smoothing by angle splits the normals at every edge whose two faces meet at more than the
angle (a crease: a floor meeting a wall, a bevel's edges on a coarse high) and averages them,
angle-weighted, over the faces around each vertex that are connected through smooth edges
(one *fan*). Separate parts never share a normal. Vertices with no crease at them (all of a
sculpt's, almost) take the plain angle-weighted normal of every face at their position, so a
crease-free high costs what plain smoothing costs.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bakery.mesh import Mesh, face_normals, pair_labels, smooth_vertex_normals, weld_labels

DEFAULT_ANGLE = 40.0  # degrees: see docs/hard-surface.md, "High normals" (samples/bench_normals.py)


def _position_labels(mesh: Mesh) -> np.ndarray:
    """(V,) int64: one label per welded position and part."""
    weld = weld_labels(mesh.vertices)
    if mesh.part is not None and len(mesh.faces):
        vpart = np.zeros(len(mesh.vertices), np.int64)
        vpart[mesh.faces.reshape(-1)] = np.repeat(np.asarray(mesh.part, np.int64), 3)
        weld = pair_labels(weld, vpart)
    return weld


def _edges(label_faces: np.ndarray):
    """Undirected edges of the faces (F, 3) of position labels, sorted: (key (3F,) sorted,
    order (3F,): the edge slot 3 f + k (edge k from corner k to corner k+1) of each)."""
    a = label_faces
    b = np.roll(label_faces, -1, axis=1)
    lo, hi = np.minimum(a, b).reshape(-1), np.maximum(a, b).reshape(-1)
    key = lo * (int(hi.max()) + 1 if hi.size else 1) + hi
    order = np.argsort(key, kind="stable")
    return key[order], order


def crease_edges(mesh: Mesh, angle_deg: float, faces: np.ndarray | None = None, pos: np.ndarray | None = None):
    """The edges between two faces (of one part) and whether their faces meet at more than
    angle_deg: (face pairs (E, 2) int64, corner pairs (E, 2, 2): the two faces' corner slots
    3 f + k at the edge's two ends, sharp (E,) bool). Non-manifold edges pair each face with the
    next one around the edge. faces : (k,) only the edges among these faces (every face by
    default); pos : (V,) the position labels, when already made."""
    pos = _position_labels(mesh) if pos is None else pos
    sub = np.arange(mesh.n_faces) if faces is None else np.asarray(faces, np.int64)
    L = pos[mesh.faces[sub]]
    key, order = _edges(L)
    same = key[1:] == key[:-1]
    i = np.flatnonzero(same)  # consecutive slots of one edge
    s0, s1 = order[i], order[i + 1]
    f0, k0 = np.divmod(s0, 3)
    f1, k1 = np.divmod(s1, 3)
    f0, f1 = sub[f0], sub[f1]
    L = pos[mesh.faces]
    n, _ = face_normals(mesh.vertices, mesh.faces[np.concatenate([f0, f1])])
    cos = np.einsum("ij,ij->i", n[:len(f0)], n[len(f0):])
    sharp = cos < np.cos(np.radians(angle_deg)) - 1e-12
    # the corners at each end: edge k runs from corner k to corner k+1 of its face; the other
    # face meets the same positions at whichever of its corners hold them
    a0, b0 = 3 * f0 + k0, 3 * f0 + (k0 + 1) % 3
    la = L.reshape(-1)[a0]
    c1 = 3 * f1 + k1
    d1 = 3 * f1 + (k1 + 1) % 3
    a1 = np.where(L.reshape(-1)[c1] == la, c1, d1)
    b1 = np.where(a1 == c1, d1, c1)
    corners = np.stack([np.stack([a0, a1], 1), np.stack([b0, b1], 1)], 1)
    return np.stack([f0, f1], 1), corners, sharp


def angle_normals(mesh: Mesh, angle_deg: float = DEFAULT_ANGLE) -> Mesh:
    """The mesh with normals smoothed by angle: split at edges sharper than angle_deg (180:
    smooth everywhere; 0: one normal per face). Vertices are split where a position takes
    more than one normal (the faces index the new vertices); the rest keep their index."""
    V = len(mesh.vertices)
    smooth = smooth_vertex_normals(mesh.vertices, mesh.faces, mesh.part)
    if mesh.n_faces == 0:
        return _with(mesh, smooth)
    if angle_deg >= 180.0:
        return _with(mesh, smooth)
    # two faces at a position meeting at more than the angle cannot both be within half of it
    # of the position's plain smooth normal: only faces at positions where some face is that
    # far from it can have a crease (none of a sculpt's, almost)
    far = _far_corners(mesh, smooth, np.cos(np.radians(angle_deg / 2)))
    if not far.any():
        return _with(mesh, smooth)
    pos = _position_labels(mesh)
    suspect = np.zeros(int(pos.max()) + 1, bool)
    suspect[pos[mesh.faces[far]]] = True
    near = np.flatnonzero(suspect[pos[mesh.faces]].any(axis=1))
    pairs, corners, sharp = crease_edges(mesh, angle_deg, near, pos)
    if not sharp.any():
        return _with(mesh, smooth)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    L = pos[mesh.faces].reshape(-1)  # (3F,) position of each corner
    # only positions a crease touches can take more than one normal
    at_crease = np.zeros(int(pos.max()) + 1, bool)
    at_crease[L[corners[sharp].reshape(-1)]] = True
    sel = np.flatnonzero(at_crease[L])  # the corners there
    local = np.full(len(L), -1, np.int64)
    local[sel] = np.arange(len(sel))
    # corners of neighbouring faces at the same position are one fan across a smooth edge
    links = corners[~sharp].reshape(-1, 2)
    links = links[local[links[:, 0]] >= 0]
    m = len(sel)
    graph = coo_matrix((np.ones(len(links), np.int8), (local[links[:, 0]], local[links[:, 1]])), shape=(m, m))
    _, fan = connected_components(graph, directed=False)
    # angle-weighted face normals summed per fan
    from bakery.mesh import corner_angles

    w = corner_angles(mesh.vertices, mesh.faces).reshape(-1)[sel]
    fnorm = face_normals(mesh.vertices, mesh.faces[sel // 3])[0]
    acc = np.zeros((int(fan.max()) + 1, 3))
    for k in range(3):
        acc[:, k] = np.bincount(fan, weights=w * fnorm[:, k], minlength=len(acc))
    length = np.linalg.norm(acc, axis=1)
    fan_n = np.where(length[:, None] > 0, acc / np.where(length > 0, length, 1.0)[:, None], _first_face_normal(fan, fnorm))
    # new vertices: one per (vertex, fan) at the crease corners
    vert = mesh.faces.reshape(-1)[sel]
    key = pair_labels(vert, fan)
    uniq, first = np.unique(key, return_index=True)
    new_index = np.arange(len(uniq)) + V
    faces = mesh.faces.reshape(-1).copy()
    faces[sel] = new_index[np.searchsorted(uniq, key)]
    src = vert[first]
    normals = np.concatenate([smooth, fan_n[fan[first]]])
    return _with(mesh, normals, faces.reshape(-1, 3), src)


def _far_corners(mesh: Mesh, normals: np.ndarray, cos_limit: float, piece: int = 1 << 16) -> np.ndarray:
    """(F, 3) bool: corners whose face normal is farther than the limit from the vertex normal
    (computed `piece` faces at a time: no whole-mesh temporaries)."""
    out = np.empty((mesh.n_faces, 3), bool)
    for a in range(0, mesh.n_faces, piece):
        f = mesh.faces[a:a + piece]
        n, _ = face_normals(mesh.vertices, f)
        vn = normals[f]
        d = vn[:, :, 0] * n[:, 0, None] + vn[:, :, 1] * n[:, 1, None] + vn[:, :, 2] * n[:, 2, None]
        np.less(d, cos_limit, out=out[a:a + piece])
    return out


def _first_face_normal(fan: np.ndarray, fnorm: np.ndarray) -> np.ndarray:
    """(fans, 3): the face normal of each fan's first corner (for fans whose sum cancels)."""
    out = np.zeros((int(fan.max()) + 1, 3))
    out[fan[::-1]] = fnorm[::-1]
    return out


def _with(mesh: Mesh, normals: np.ndarray, faces: np.ndarray | None = None, src: np.ndarray | None = None) -> Mesh:
    """The mesh with these vertex normals; with faces and src, vertices V.. are copies of the
    vertices src (every per-vertex attribute copied), indexed by the new faces."""
    if faces is None:
        return dataclasses.replace(mesh, normals=normals)
    extra = {}
    for name in ("vertices", "uv", "uv1", "tangents", "colors"):
        a = getattr(mesh, name)
        if a is not None:
            extra[name] = np.concatenate([a, a[src]])
    return dataclasses.replace(mesh, faces=faces.astype(mesh.faces.dtype), normals=normals, **extra)


def looks_faceted(mesh: Mesh, angle_deg: float = DEFAULT_ANGLE) -> bool:
    """Whether the mesh's stored normals are one per face (within 0.5 degree at 90% of its
    corners) where smoothing by angle_deg would not be: a curved high exported faceted. A box
    (flat faces: smoothing by angle keeps the face normals too) or a smooth high is not."""
    if mesh.normals is None or mesh.n_faces == 0:
        return False
    # the common case, a smooth high, told from 16,384 faces spread over the mesh
    few = np.unique(np.linspace(0, mesh.n_faces - 1, min(mesh.n_faces, 1 << 14)).astype(np.int64))
    some = dataclasses.replace(mesh, faces=mesh.faces[few])
    if (~_far_corners(some, mesh.normals, np.cos(np.radians(0.5)))).mean() <= 0.9:
        return False
    # a faceted export splits every vertex per face (one normal each); one whose faces share
    # their vertices shades smoothly across them, however fine its faces
    uses = np.bincount(mesh.faces.reshape(-1), minlength=len(mesh.vertices))
    if (uses[mesh.faces] > 1).mean() > 0.5:
        return False
    n, area2 = face_normals(mesh.vertices, mesh.faces)
    flat = ~_far_corners(mesh, mesh.normals, np.cos(np.radians(0.5)))
    if flat.mean() <= 0.9:
        return False
    smooth = angle_normals(dataclasses.replace(mesh, normals=None), angle_deg)
    curved = _far_corners(smooth, smooth.normals, np.cos(np.radians(0.5))) & (area2 > 0)[:, None]
    return bool(curved.mean() > 0.1 and (flat & curved).sum() > 0.9 * curved.sum())


def high_normals(high: Mesh, mode: str = "file", angle_deg: float = DEFAULT_ANGLE) -> tuple[Mesh, int, list[str]]:
    """The high's shading normals for a bake: its own (mode "file", when it has them), else
    smoothed by angle. Returns the mesh, the zero-length stored normals replaced, and warnings
    (a curved high whose stored normals are one per face bakes faceted maps)."""
    from bakery.mesh import with_normals

    if mode == "file" and high.normals is not None:
        out, bad = with_normals(high)
        warnings = []
        if looks_faceted(out, angle_deg):
            warnings.append(f"{high.name}: the high's normals are one per face (faceted), so the maps show its "
                            f"facets: --high-normals angle smooths them (split at edges sharper than "
                            f"--high-smooth-angle, {angle_deg:g} degrees)")
        return out, bad, warnings
    return angle_normals(high, angle_deg), 0, []
