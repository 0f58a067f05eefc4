"""MikkTSpace tangent frames, vectorized: the frames Blender, Unity, Unreal and glTF viewers use.

This follows the reference algorithm (Mikkelsen 2008, ``mikktspace.c``, default angular
threshold 180 degrees) step by step, with numpy in place of its per-triangle loops:

1. weld corners whose position, normal and UV are bit-identical (float32, as engines pass them);
2. per triangle, the UV-gradient directions vOs, vOt (eq. 18/19), normalized and flipped by
   the sign of the UV area; a triangle with zero UV area or zero gradients is "group with any";
3. triangles sharing an edge (same welded indices, opposite direction) are neighbours;
4. around each welded vertex, corners of neighbouring triangles with the same UV orientation
   form a group (connected components);
5. a group's tangent is the sum of its triangles' vOs projected into the vertex's tangent
   plane, normalized and weighted by the corner angle measured in that plane, then normalized;
   the handedness sign is +1 for orientation-preserving groups and -1 for mirrored ones.

Triangles with repeated welded vertices are degenerate: they take the frame of the first good
corner at the same vertex, as ``mikktspace.c`` does. Where the reference leaves a zero tangent
(a vertex with no usable triangle), this module substitutes a unit vector perpendicular to the
normal and counts it, so that no frame is ever zero or NaN.
"""

from __future__ import annotations

import dataclasses

import numpy as np

# FLT_MIN: mikktspace's NotZero() threshold
_FLT_MIN = float(np.finfo(np.float32).tiny)


@dataclasses.dataclass(frozen=True)
class TangentFrames:
    """Per-corner MikkTSpace output.

    tangent : (F, 3, 3) float64 unit tangents
    sign : (F, 3) float64 bitangent sign, +1 or -1 (B = sign * cross(N, T))
    degenerate_triangles : triangles with repeated welded vertices or zero UV area
    fallback_corners : corners whose reference tangent was zero and got a substitute
    """

    tangent: np.ndarray
    sign: np.ndarray
    degenerate_triangles: int
    fallback_corners: int


def _unit(a: np.ndarray) -> np.ndarray:
    """Normalize along the last axis, leaving (near-)zero vectors as they are (VNotZero)."""
    length = np.linalg.norm(a, axis=-1, keepdims=True)
    return np.where(length > _FLT_MIN, a / np.where(length > _FLT_MIN, length, 1.0), a)


def _weld(positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray) -> np.ndarray:
    """Welded vertex index (3F,) of each corner: equal float32 position, normal and UV (-0.0
    equal to 0.0: the C code compares with ==)."""
    from bakery.mesh import row_labels

    key = np.concatenate(
        [positions.reshape(-1, 3), normals.reshape(-1, 3), uvs.reshape(-1, 2)], axis=1
    ).astype(np.float32)
    return row_labels(key)


def _perpendicular(n: np.ndarray) -> np.ndarray:
    """Some unit vector perpendicular to each unit row of n (k, 3)."""
    axis = np.zeros_like(n)
    axis[np.arange(len(n)), np.argmin(np.abs(n), axis=1)] = 1.0
    t = axis - np.einsum("ij,ij->i", axis, n)[:, None] * n
    return t / np.linalg.norm(t, axis=1, keepdims=True)


def mikktspace(positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray) -> TangentFrames:
    """MikkTSpace tangents of an unwelded triangle list.

    Parameters
    ----------
    positions : (F, 3, 3) float
        Corner positions.
    normals : (F, 3, 3) float
        Corner normals, unit length (as the renderer will interpolate them).
    uvs : (F, 3, 2) float
        Corner texture coordinates.

    Returns
    -------
    TangentFrames
    """
    P = np.asarray(positions, dtype=np.float64)
    N = np.asarray(normals, dtype=np.float64)
    T = np.asarray(uvs, dtype=np.float64)
    F = P.shape[0]
    if P.shape != (F, 3, 3) or N.shape != (F, 3, 3) or T.shape != (F, 3, 2):
        raise ValueError(f"expected (F,3,3), (F,3,3), (F,3,2); got {P.shape}, {N.shape}, {T.shape}")
    tangent = np.zeros((F, 3, 3))
    sign = np.ones((F, 3))
    if F == 0:
        return TangentFrames(tangent, sign, 0, 0)

    idx = _weld(P, N, T).reshape(F, 3)
    degenerate = (idx[:, 0] == idx[:, 1]) | (idx[:, 1] == idx[:, 2]) | (idx[:, 0] == idx[:, 2])

    # -- step 2: per-triangle UV gradient directions (mikktspace InitTriInfo)
    d1 = P[:, 1] - P[:, 0]
    d2 = P[:, 2] - P[:, 0]
    t21 = T[:, 1] - T[:, 0]
    t31 = T[:, 2] - T[:, 0]
    area2 = t21[:, 0] * t31[:, 1] - t21[:, 1] * t31[:, 0]
    orient = area2 > 0
    vOs = t31[:, 1, None] * d1 - t21[:, 1, None] * d2
    vOt = -t31[:, 0, None] * d1 + t21[:, 0, None] * d2
    len_s = np.linalg.norm(vOs, axis=1)
    len_t = np.linalg.norm(vOt, axis=1)
    nz_area = np.abs(area2) > _FLT_MIN
    fs = np.where(orient, 1.0, -1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        vOs = np.where((nz_area & (len_s > _FLT_MIN))[:, None], vOs * (fs / len_s)[:, None], 0.0)
        vOt = np.where((nz_area & (len_t > _FLT_MIN))[:, None], vOt * (fs / len_t)[:, None], 0.0)
        abs_area = np.where(nz_area, np.abs(area2), 1.0)
        valid = nz_area & (len_s / abs_area > _FLT_MIN) & (len_t / abs_area > _FLT_MIN)
    valid &= ~degenerate

    # -- step 3: neighbours across edges (directed edge (a, b) meets (b, a))
    good = np.flatnonzero(~degenerate)
    a = idx[good]
    b = np.roll(a, -1, axis=1)  # edge i runs from corner i to corner i+1
    nv = int(idx.max()) + 1
    # manifold edges only: exactly one edge each way. Sorted by the undirected edge and then by
    # direction (a < b last), such an edge is a run of two: b > a, then a < b.
    lo, hi = np.minimum(a, b).reshape(-1), np.maximum(a, b).reshape(-1)
    skey = (lo * nv + hi) * 2 + (a < b).reshape(-1)
    order = np.argsort(skey)
    sk = skey[order]
    und = sk >> 1
    n_e = len(sk)
    pair = np.zeros(n_e, bool)  # sorted position i starts a manifold pair (i, i + 1)
    if n_e > 1:
        pair[:-1] = (und[1:] == und[:-1]) & ((sk[:-1] & 1) == 0) & ((sk[1:] & 1) == 1)
        pair[1:-1] &= und[:-2] != und[1:-1]
        pair[:-2] &= und[2:] != und[:-2]
    first = np.flatnonzero(pair)
    neighbour_edge = np.full(n_e, -1, np.int64)  # flat edge slot in good-triangle order
    neighbour_edge[order[first]] = order[first + 1]
    neighbour_edge[order[first + 1]] = order[first]
    nb_tri = np.where(neighbour_edge >= 0, good[neighbour_edge // 3], -1).reshape(-1, 3)
    nb_slot = np.where(neighbour_edge >= 0, neighbour_edge % 3, -1).reshape(-1, 3)

    # a "group with any" triangle takes the orientation of a usable neighbour (in the
    # reference, of the first group to reach it)
    gwa = np.flatnonzero(~valid[good])
    if gwa.size:
        nbt = nb_tri[gwa]
        has = (nbt >= 0) & valid[np.maximum(nbt, 0)]
        first = np.argmax(has, axis=1)
        pick = nbt[np.arange(len(gwa)), first]
        ok = has.any(axis=1)
        orient[good[gwa[ok]]] = orient[pick[ok]]

    # -- step 4: groups of corners around each welded vertex
    # corner (f, i) is linked to the neighbour across edge i (from v_i to v_i+1): in the
    # neighbour that edge runs v_i+1 -> v_i, so v_i is the neighbour's corner slot+1
    f_rows = np.repeat(good, 3)
    ci = np.tile(np.arange(3), len(good))
    g = nb_tri.reshape(-1)
    gs = nb_slot.reshape(-1)
    link = g >= 0
    same = link.copy()
    same[link] = orient[f_rows[link]] == orient[g[link]]
    src = f_rows[same] * 3 + ci[same]
    dst = g[same] * 3 + (gs[same] + 1) % 3
    n_nodes = 3 * F
    label = _fan_components(n_nodes, src, dst)

    # -- step 5: per-group tangent (mikktspace EvalTspace)
    n = N.reshape(F, 3, 3)
    vs = vOs[:, None, :] - np.einsum("fck,fk->fc", n, vOs)[:, :, None] * n
    vs = _unit(vs)
    p1 = P
    p0 = np.roll(P, 1, axis=1)  # previous corner
    p2 = np.roll(P, -1, axis=1)  # next corner
    e1 = p0 - p1
    e2 = p2 - p1
    e1 = _unit(e1 - np.einsum("fck,fck->fc", n, e1)[:, :, None] * n)
    e2 = _unit(e2 - np.einsum("fck,fck->fc", n, e2)[:, :, None] * n)
    angle = np.arccos(np.clip(np.einsum("fck,fck->fc", e1, e2), -1.0, 1.0))
    contrib = np.where(valid[:, None, None], angle[:, :, None] * vs, 0.0).reshape(-1, 3)
    lab = label.reshape(-1)
    acc = np.zeros((int(lab.max()) + 1, 3))
    for k in range(3):  # bincount per component: faster and deterministic vs np.add.at
        acc[:, k] = np.bincount(lab, weights=contrib[:, k], minlength=len(acc))
    tang = _unit(acc[lab]).reshape(F, 3, 3)
    sgn = np.where(orient, 1.0, -1.0)[:, None].repeat(3, axis=1)

    # -- degenerate triangles copy the frame of the first good corner at the same vertex
    if degenerate.any():
        good_corners = np.flatnonzero(np.repeat(~degenerate, 3))
        flat_idx = idx.reshape(-1)
        first_at = np.full(nv, -1, dtype=np.int64)
        # reversed assignment leaves the first occurrence in place
        first_at[flat_idx[good_corners[::-1]]] = good_corners[::-1]
        deg_corners = np.flatnonzero(np.repeat(degenerate, 3))
        src_c = first_at[flat_idx[deg_corners]]
        has = src_c >= 0
        tflat = tang.reshape(-1, 3)
        sflat = sgn.reshape(-1)
        tflat[deg_corners[has]] = tflat[src_c[has]]
        sflat[deg_corners[has]] = sflat[src_c[has]]
        tflat[deg_corners[~has]] = 0.0

    # -- never zero: substitute a perpendicular where the reference has nothing
    tflat = tang.reshape(-1, 3)
    zero = np.linalg.norm(tflat, axis=1) < 0.5
    if zero.any():
        nflat = _unit(n.reshape(-1, 3)[zero])
        nflat[np.linalg.norm(nflat, axis=1) < 0.5] = (0.0, 0.0, 1.0)
        tflat[zero] = _perpendicular(nflat)
    return TangentFrames(
        tangent=tang,
        sign=sgn,
        degenerate_triangles=int((degenerate | ~valid).sum()),
        fallback_corners=int(zero.sum()),
    )


def mesh_tangents(mesh) -> TangentFrames:
    """MikkTSpace frames of a :class:`bakery.mesh.Mesh` with normals and UVs."""
    return mikktspace(mesh.vertices[mesh.faces], mesh.normals[mesh.faces], mesh.uv[mesh.faces])


def _fan_components(n: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Connected components of an undirected graph whose components are small (corners around
    one vertex): every node takes the smallest node index of its component.

    Min-label propagation along the edges with pointer jumping; the rounds grow with the
    logarithm of a fan's size, not with the mesh.
    """
    label = np.arange(n)
    if not len(src):
        return label
    while True:
        low = np.minimum(label[src], label[dst])
        new = label.copy()
        np.minimum.at(new, label[src], low)  # hook each edge's two roots onto the smaller
        np.minimum.at(new, label[dst], low)
        new = np.minimum(new, new[label])
        while True:  # pointer jumping: follow labels to their roots
            jumped = new[new]
            if np.array_equal(jumped, new):
                break
            new = jumped
        if np.array_equal(new, label):
            return label
        label = new

