"""Charts for a big high, made on a simplified proxy and carried to the high (`--order uv-first`).

xatlas's chart segmentation grows superlinearly with the triangle count (28 s at 100k triangles,
past 600 s at 300k, and it crashes at 1M), so above `DIRECT_LIMIT` triangles uv-first charts a
proxy: the high decimated to `proxy_faces(target)` triangles (fast-simplification), unwrapped and
packed by xatlas. Each high triangle then takes the chart of the proxy triangle met by a ray from
its centroid along its normal, and each (high vertex, chart) pair gets the UV of the point its
own ray (along its smooth normal) meets on the proxy: interpolated on the proxy triangle when
that triangle is in the same chart, else extended past the edge of the chart's triangle its face
met (the chart's affine map, continued). The high then has real charts, laid out as xatlas packed
them, and pymeshlab's UV-preserving collapse makes the low from it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bakery.mesh import Mesh, face_normals, pair_labels, smooth_vertex_normals

DIRECT_LIMIT = 60_000  # xatlas on the high itself up to this many triangles (about 15 s)


def proxy_faces(target: int) -> int:
    """Triangles of the proxy: four times the low's, within 20k..50k (xatlas takes a few seconds
    there, and the charts follow the high's shape closely enough to carry)."""
    return int(np.clip(4 * target, 20_000, 50_000))


def _plane_barycentrics(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(n, 3) barycentrics of points p (n, 3) projected on the planes of triangles tri (n, 3, 3),
    unbounded (outside the triangle they extrapolate); the centroid's for degenerate triangles."""
    a = tri[:, 0]
    e1, e2, d = tri[:, 1] - a, tri[:, 2] - a, p - a
    d00, d01, d11 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    d20, d21 = (d * e1).sum(1), (d * e2).sum(1)
    den = d00 * d11 - d01 * d01
    ok = np.abs(den) > 1e-30 * np.maximum(d00 * d11, 1e-300)
    den = np.where(ok, den, 1.0)
    s, t = (d11 * d20 - d01 * d21) / den, (d00 * d21 - d01 * d20) / den
    out = np.stack([1 - s - t, s, t], axis=1)
    out[~ok] = 1.0 / 3.0
    return out


def carry_charts(high: Mesh, charted_proxy: Mesh) -> tuple[Mesh, dict]:
    """The high with the proxy's charts and UVs (vertices split where charts meet).

    charted_proxy : the proxy with UVs, its vertices split at chart seams (xatlas's output).
    Returns the charted high and counts for the report.
    """
    from scipy.spatial import cKDTree

    from bakery.bake.rays import RayCaster
    from bakery.low.uv import _edge_components

    _, chart = _edge_components(charted_proxy.faces)  # charts: faces linked through shared vertices
    normals = high.normals if high.normals is not None else smooth_vertex_normals(high.vertices, high.faces)
    search = 0.05 * high.diagonal()
    caster = RayCaster(charted_proxy.vertices, charted_proxy.faces)
    try:
        fn, _ = face_normals(high.vertices, high.faces)
        centroid = high.vertices[high.faces].mean(axis=1)
        hits = caster.closest_hits(centroid, fn, search, search)
        face_proxy = hits.face.copy()
        lost = ~hits.hit
        if lost.any():  # nothing within reach along the normal: the nearest proxy triangle
            tree = cKDTree(charted_proxy.vertices[charted_proxy.faces].mean(axis=1))
            face_proxy[lost] = tree.query(centroid[lost])[1]
        face_chart = chart[face_proxy]
        # one UV per (high vertex, chart of its faces)
        corner_v = high.faces.reshape(-1)
        corner_chart = np.repeat(face_chart, 3)
        label = pair_labels(corner_v, corner_chart)
        n_labels = int(label.max()) + 1
        first = np.empty(n_labels, np.int64)
        first[label[::-1]] = np.arange(len(label))[::-1]  # each label's first corner
        v_of, c_of = corner_v[first], corner_chart[first]
        pf_of = np.repeat(face_proxy, 3)[first]
        vh = caster.closest_hits(high.vertices[v_of], normals[v_of], search, search)
    finally:
        caster.close()
    puv = charted_proxy.uv[charted_proxy.faces]  # (Fp, 3, 2)
    inside = vh.hit & (chart[np.where(vh.hit, vh.face, 0)] == c_of)
    uv = np.empty((n_labels, 2))
    u, v = vh.u[inside].astype(np.float64), vh.v[inside].astype(np.float64)
    bary = np.stack([1 - u - v, u, v], axis=1)
    uv[inside] = np.einsum("nk,nkj->nj", bary, puv[vh.face[inside]])
    out_ = ~inside
    tri = charted_proxy.vertices[charted_proxy.faces[pf_of[out_]]]
    uv[out_] = np.einsum("nk,nkj->nj", _plane_barycentrics(high.vertices[v_of[out_]], tri), puv[pf_of[out_]])
    mesh = dataclasses.replace(high, vertices=high.vertices[v_of], faces=label.reshape(-1, 3).astype(np.int64),
                               normals=normals[v_of], uv=uv, tangents=None, colors=None, uv1=None,
                               part=high.part)
    counts = {"proxy_triangles": int(charted_proxy.n_faces), "charts": int(chart.max()) + 1,
              "faces_without_ray_hit": int(lost.sum()), "vertices_extended": int(out_.sum())}
    return mesh, counts
