"""UV parameterization: xatlas charts (isolated in a child process), the classic two-step
projections (planar, cylindrical, spherical, box), and UV quality statistics.

xatlas (0.0.11) segfaults on some inputs, so it always runs in a forked child with a time
limit: a crash or a timeout becomes an :class:`XatlasFailed`, which the pipeline turns into a
fallback (box projection with packed charts) and a warning in the report.
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import multiprocessing as mp
import os
import time

import numpy as np

from bakery.errors import BakeryError
from bakery.mesh import Mesh, face_normals, weld_positions

log = logging.getLogger(__name__)


class UVMethod(enum.Enum):
    """How the low mesh gets its UVs."""

    XATLAS = "xatlas"  # segmentation into charts and packing (the default)
    PLANAR = "planar"  # project onto the plane of the two largest extents
    CYLINDRICAL = "cylindrical"  # around the longest axis; seam where the angle wraps
    SPHERICAL = "spherical"  # longitude / latitude around the centre; seam and poles cut
    BOX = "box"  # cube mapping: each face to the axis plane of its normal, charts packed


class XatlasFailed(BakeryError):
    """The xatlas child process crashed or ran out of time."""


@dataclasses.dataclass(frozen=True)
class UVOptions:
    """Parameterization options.

    method : which parameterization.
    resolution : texels of the map the charts are packed for (sets padding in UV units); 0 with
        texels_per_unit: the atlas's own size, the least square that holds the charts at that
        density (parameterize's info: atlas_size).
    padding : texels between charts in the atlas.
    texels_per_unit : xatlas texel density (texels per mesh unit); 0 lets xatlas choose from
        the resolution.
    timeout : seconds xatlas may run before it is stopped (and the fallback used).
    """

    method: UVMethod = UVMethod.XATLAS
    resolution: int = 1024
    padding: int = 4
    texels_per_unit: float = 0.0
    timeout: float = 600.0


# -- xatlas in a child process -------------------------------------------------------------

def _xatlas_child(conn, positions, indices, normals, resolution, padding, texels_per_unit, uvs=None):
    import faulthandler

    faulthandler.disable()  # a crash here is expected and handled by the parent: no dump
    try:
        _xatlas_work(conn, positions, indices, normals, resolution, padding, texels_per_unit, uvs)
    except BaseException:  # noqa: BLE001 - told to the parent in words; no traceback on the terminal
        try:
            conn.send(("failed", "xatlas made no charts of the mesh (its triangles have no area to chart, or "
                                 "xatlas refused them)"))
            conn.close()
        finally:
            os._exit(1)


def _xatlas_work(conn, positions, indices, normals, resolution, padding, texels_per_unit, uvs):
    import xatlas

    atlas = xatlas.Atlas()
    atlas.add_mesh(positions, indices, normals, uvs)
    chart = xatlas.ChartOptions()
    if uvs is not None:
        chart.use_input_mesh_uvs = True  # keep the given charts, only pack them
    pack = xatlas.PackOptions()
    pack.resolution = int(resolution)
    pack.padding = int(padding)
    pack.bilinear = True
    pack.blockAlign = False
    if texels_per_unit > 0:
        pack.texels_per_unit = float(texels_per_unit)
    atlas.generate(chart, pack)
    vmapping, idx, uv = atlas.get_mesh(0)
    conn.send((np.asarray(vmapping), np.asarray(idx), np.asarray(uv), int(atlas.chart_count),
               float(atlas.utilization), int(atlas.width), int(atlas.height)))
    conn.close()


def xatlas_charts(vertices, faces, normals=None, *, resolution=1024, padding=4, texels_per_unit=0.0, timeout=600.0,
                  uvs=None):
    """Charts and packing by xatlas, run in a child process.

    Returns
    -------
    vmapping : (V', ) int64 original vertex of each new vertex
    faces : (F, 3) int64 triangles over the new vertices (same order as the input)
    uv : (V', 2) float64 in [0, 1], v up
    info : dict with chart_count, utilization, atlas width and height

    With `uvs` (V, 2), the charts those UVs define are kept and only packed anew.

    Raises XatlasFailed when the child crashes (e.g. SIGSEGV) or exceeds `timeout` seconds.
    """
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    parent, child = ctx.Pipe(duplex=False)
    args = (np.ascontiguousarray(vertices, dtype=np.float32), np.ascontiguousarray(faces, dtype=np.uint32),
            None if normals is None else np.ascontiguousarray(normals, dtype=np.float32), resolution, padding,
            texels_per_unit, None if uvs is None else np.ascontiguousarray(uvs, dtype=np.float32))
    proc = ctx.Process(target=_xatlas_child, args=(child, *args), daemon=True)
    t0 = time.perf_counter()
    proc.start()
    child.close()
    try:
        if not parent.poll(timeout):
            raise XatlasFailed(f"xatlas did not finish within {timeout:g} s")
        try:
            result = parent.recv()
            if len(result) == 2 and result[0] == "failed":
                raise XatlasFailed(result[1])
        except EOFError:
            proc.join(5)
            code = proc.exitcode
            how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
            raise XatlasFailed(f"xatlas crashed ({how}) after {time.perf_counter() - t0:.1f} s") from None
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join(5)
        parent.close()
    vmapping, idx, uv, charts, util, w, h = result
    uv = np.asarray(uv, dtype=np.float64).copy()
    info = {"chart_count": charts, "utilization": util, "atlas_width": w, "atlas_height": h}
    if not resolution:  # an atlas of xatlas' size, W x H: UVs of the square map that holds it
        size = max(w, h, 1)
        uv *= np.array([w, h], np.float64) / size
        info.update(atlas_size=size, utilization=util * w * h / float(size * size))
    # xatlas' v runs down the atlas image; bakery's UV origin is bottom-left
    uv[:, 1] = 1.0 - uv[:, 1]
    return np.asarray(vmapping, dtype=np.int64), np.asarray(idx, dtype=np.int64).reshape(-1, 3), uv, info


def repack(mesh: Mesh, options: "UVOptions") -> tuple[Mesh, dict]:
    """Pack a mesh's existing charts anew with xatlas (after UV-preserving simplification moved
    chart boundaries). Falls back to the input when xatlas fails."""
    try:
        vmap, faces, uv, info = xatlas_charts(mesh.vertices, mesh.faces, mesh.normals, resolution=options.resolution,
                                              padding=options.padding, timeout=options.timeout, uvs=mesh.uv)
    except XatlasFailed as exc:
        return mesh, {"repack_failed": str(exc)}
    return dataclasses.replace(mesh, vertices=mesh.vertices[vmap], faces=faces,
                               normals=None if mesh.normals is None else mesh.normals[vmap], uv=uv,
                               uv1=None if mesh.uv1 is None else mesh.uv1[vmap]), info


def overlapping_faces(mesh: Mesh, resolution: int = 1024) -> np.ndarray:
    """Triangles whose UV interiors overlap another's on a map of the given resolution."""
    from bakery.bake.texels import UVRaster

    raster = UVRaster(mesh.uv[mesh.faces], resolution, resolution, max_samples=1 << 20)
    found = [raster.rasterize(*band).overlap_faces for band in raster.bands]
    return np.unique(np.concatenate(found)) if found else np.zeros(0, np.int64)


def detach_and_repack(mesh: Mesh, options: "UVOptions") -> tuple[Mesh, dict]:
    """Make UVs overlap-free: triangles that overlap others become charts of their own (their
    true shape, laid flat), then all charts are packed anew by xatlas. Triangles keep their
    order and corners."""
    bad = overlapping_faces(mesh, options.resolution)
    info = {"detached_triangles": int(bad.size)}
    if bad.size:
        flat = per_triangle(dataclasses.replace(mesh, faces=mesh.faces[bad]), padding_uv=0.0)
        keep = np.setdiff1d(np.arange(mesh.n_faces), bad)
        n = len(mesh.vertices)
        # the detached triangles at the texel density of the rest (UV area per 3D area)
        t3 = mesh.vertices[mesh.faces[keep]]
        tu = mesh.uv[mesh.faces[keep]]
        a3 = np.linalg.norm(np.cross(t3[:, 1] - t3[:, 0], t3[:, 2] - t3[:, 0]), axis=1).sum()
        du1, du2 = tu[:, 1] - tu[:, 0], tu[:, 2] - tu[:, 0]
        au = np.abs(du1[:, 0] * du2[:, 1] - du1[:, 1] * du2[:, 0]).sum()
        density = np.sqrt(au / a3) if a3 > 0 and au > 0 else 1.0
        fl = flat.vertices[flat.faces]
        fu = flat.uv[flat.faces]
        f3 = np.linalg.norm(np.cross(fl[:, 1] - fl[:, 0], fl[:, 2] - fl[:, 0]), axis=1).sum()
        g1, g2 = fu[:, 1] - fu[:, 0], fu[:, 2] - fu[:, 0]
        fa = np.abs(g1[:, 0] * g2[:, 1] - g1[:, 1] * g2[:, 0]).sum()
        flat_scale = density * np.sqrt(f3 / fa) if fa > 0 else 1.0
        faces = mesh.faces.copy()
        faces[bad] = flat.faces + n  # every triangle keeps its place: per-face data stays valid
        mesh = dataclasses.replace(
            mesh,
            vertices=np.concatenate([mesh.vertices, flat.vertices]),
            faces=faces,
            normals=None if mesh.normals is None else np.concatenate([mesh.normals, flat.normals]),
            uv=np.concatenate([mesh.uv, flat.uv * flat_scale]),
        )
    out, pinfo = repack(mesh, options)
    info.update(pinfo)
    return out, info


# -- projections ---------------------------------------------------------------------------

def _frame(vertices):
    """Centre and principal axes (rows, largest extent first) of a point set."""
    c = (vertices.min(axis=0) + vertices.max(axis=0)) / 2.0
    ext = vertices.max(axis=0) - vertices.min(axis=0)
    order = np.argsort(-ext, kind="stable")
    return c, np.eye(3)[order]


def _split_corners(mesh: Mesh, corner_uv: np.ndarray) -> Mesh:
    """A mesh whose vertices are split wherever the per-corner UVs differ.

    corner_uv : (F, 3, 2) float64. Normals follow their original vertex.
    """
    F = mesh.n_faces
    orig = mesh.faces.reshape(-1)
    key = np.concatenate([orig[:, None].astype(np.float64), corner_uv.reshape(-1, 2)], axis=1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    vmap = orig[first]
    return dataclasses.replace(
        mesh,
        vertices=mesh.vertices[vmap],
        faces=inverse.reshape(F, 3).astype(np.int64),
        normals=None if mesh.normals is None else mesh.normals[vmap],
        uv=corner_uv.reshape(-1, 2)[first],
        uv1=None if mesh.uv1 is None else mesh.uv1[vmap],
        tangents=None,
    )


def _fit_unit(corner_uv: np.ndarray, margin: float) -> np.ndarray:
    """Scale and translate UVs uniformly into [margin, 1 - margin]^2."""
    flat = corner_uv.reshape(-1, 2)
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    span = float(max((hi - lo).max(), 1e-300))
    return (corner_uv - lo) * ((1.0 - 2 * margin) / span) + margin


def planar(mesh: Mesh, *, margin: float = 0.0) -> Mesh:
    """Project onto the plane of the two largest bounding-box extents (one chart)."""
    c, axes = _frame(mesh.vertices)
    tri = mesh.vertices[mesh.faces] - c
    uv = np.stack([tri @ axes[0], tri @ axes[1]], axis=-1)
    # keep the projection's orientation counter-clockwise for faces facing the third axis
    if np.linalg.det(axes) < 0:
        uv[..., 0] = -uv[..., 0]
    return _split_corners(mesh, _fit_unit(uv, margin))


def _wrap_angle(u: np.ndarray) -> np.ndarray:
    """Per-triangle seam cut: corners of a triangle that straddles the wrap get u + 1."""
    span = u.max(axis=1) - u.min(axis=1)
    straddle = span > 0.5
    u = u.copy()
    u[straddle] = np.where(u[straddle] < 0.5, u[straddle] + 1.0, u[straddle])
    return u


def cylindrical(mesh: Mesh, *, margin: float = 0.0) -> Mesh:
    """Around the longest axis: u = angle / 2 pi, v = height; seam where the angle wraps.

    u spans [0, 1 + overlap] after the seam cut and v is scaled to keep texels square, then
    everything is fitted into the unit square.
    """
    c, axes = _frame(mesh.vertices)
    ax, a1, a2 = axes[0], axes[1], axes[2]
    tri = mesh.vertices[mesh.faces] - c
    h = tri @ ax
    ang = np.arctan2(tri @ a2, tri @ a1)
    u = _wrap_angle((ang / (2 * np.pi)) % 1.0)
    radius = float(np.median(np.sqrt((tri @ a1) ** 2 + (tri @ a2) ** 2))) or 1.0
    v = h / (2 * np.pi * radius)  # same scale as u (circumference = 1)
    return _split_corners(mesh, _fit_unit(np.stack([u, v], axis=-1), margin))


def spherical(mesh: Mesh, *, margin: float = 0.0) -> Mesh:
    """Longitude / latitude around the bounding-box centre: u = lon / 2 pi, v = lat / pi + 1/2.

    The seam is cut where longitude wraps; a corner at a pole takes the mean longitude of the
    triangle's other corners, so pole triangles keep UV area.
    """
    c, axes = _frame(mesh.vertices)
    up, a1, a2 = axes[2], axes[0], axes[1]
    tri = mesh.vertices[mesh.faces] - c
    x, y, z = tri @ a1, tri @ a2, tri @ up
    r = np.sqrt(x * x + y * y + z * z)
    lat = np.arcsin(np.clip(z / np.where(r > 0, r, 1.0), -1, 1))
    lon = (np.arctan2(y, x) / (2 * np.pi)) % 1.0
    pole = np.sqrt(x * x + y * y) <= 1e-9 * np.maximum(r, 1e-300)
    u = _wrap_angle(np.where(pole, np.nan, lon))
    if pole.any():
        # the mean of the other corners (already seam-cut), ignoring NaNs
        others = np.nanmean(np.where(pole, np.nan, u), axis=1)
        u = np.where(pole, others[:, None], u)
    u = np.nan_to_num(u, nan=0.5)
    v = lat / np.pi + 0.5
    uv = np.stack([u, v / 2.0], axis=-1)  # v spans half of u's range: square texels at the equator
    return _split_corners(mesh, _fit_unit(uv, margin))


def box(mesh: Mesh, *, padding_uv: float = 4 / 1024) -> Mesh:
    """Cube mapping: faces grouped by the axis of their normal's largest component, projected
    onto that axis plane, split into connected charts, and the charts packed into the unit square.
    """
    fn, area = face_normals(mesh.vertices, mesh.faces)
    axis = np.argmax(np.abs(fn), axis=1)
    sgn = np.sign(fn[np.arange(len(fn)), axis])
    sgn[sgn == 0] = 1
    group = axis * 2 + (sgn > 0)
    tri = mesh.vertices[mesh.faces]
    # the two other axes, ordered so the projection is counter-clockwise seen from outside
    uax = np.array([1, 2, 0])[axis]
    vax = np.array([2, 0, 1])[axis]
    u = np.take_along_axis(tri, np.repeat(uax[:, None, None], 3, axis=1), axis=2)[..., 0]
    v = np.take_along_axis(tri, np.repeat(vax[:, None, None], 3, axis=1), axis=2)[..., 0]
    u = np.where(sgn[:, None] > 0, u, -u)
    corner_uv = np.stack([u, v], axis=-1)
    charts = _face_components(mesh, group)
    return _split_corners(mesh, pack_charts(corner_uv, charts, padding_uv))


def per_triangle(mesh: Mesh, *, padding_uv: float = 2 / 1024) -> Mesh:
    """Every triangle its own chart, laid out flat with its true shape: always valid, the last
    resort when nothing better can be had."""
    tri = mesh.vertices[mesh.faces]
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    l1 = np.linalg.norm(e1, axis=1)
    x2 = np.einsum("ij,ij->i", e2, e1) / np.where(l1 > 0, l1, 1.0)
    y2 = np.linalg.norm(np.cross(e1, e2), axis=1) / np.where(l1 > 0, l1, 1.0)
    uv = np.zeros((len(tri), 3, 2))
    uv[:, 1, 0] = l1
    uv[:, 2, 0] = x2
    uv[:, 2, 1] = y2
    return _split_corners(mesh, pack_charts(uv, np.arange(len(tri)), padding_uv))


def _face_components(mesh: Mesh, group: np.ndarray) -> np.ndarray:
    """Connected components of faces that share an edge (welded positions) and a group label."""
    _, weld = weld_positions(mesh.vertices)
    return _edge_components(weld[mesh.faces], group)[1]


def _edge_components(f: np.ndarray, group: np.ndarray | None = None) -> tuple[int, np.ndarray]:
    """(count, label (F,)) of the components of faces f (F, 3) linked through shared edges (by
    vertex index), only between faces of the same group when one is given."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if group is None:
        group = np.zeros(len(f), dtype=np.int64)
    a = f.reshape(-1)
    b = np.roll(f, -1, axis=1).reshape(-1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * (int(f.max()) + 1) + hi
    face = np.repeat(np.arange(len(f)), 3)
    order = np.argsort(key, kind="stable")
    k, fo = key[order], face[order]
    same = (k[1:] == k[:-1]) & (group[fo[1:]] == group[fo[:-1]])
    g = coo_matrix((np.ones(int(same.sum())), (fo[:-1][same], fo[1:][same])), shape=(len(f), len(f)))
    return connected_components(g, directed=False)


def pack_charts(corner_uv: np.ndarray, chart: np.ndarray, padding_uv: float) -> np.ndarray:
    """Pack charts (their bounding boxes) into the unit square with a shelf packer.

    corner_uv : (F, 3, 2) per-chart UVs in any common units; chart : (F,) chart label.
    Returns (F, 3, 2) UVs in [0, 1] with at least `padding_uv` between chart boxes.
    """
    labels, inv = np.unique(chart, return_inverse=True)
    n = len(labels)
    flat = corner_uv.reshape(-1, 2)
    cidx = np.repeat(inv, 3)
    lo = np.full((n, 2), np.inf)
    hi = np.full((n, 2), -np.inf)
    np.minimum.at(lo, cidx, flat)
    np.maximum.at(hi, cidx, flat)
    size = hi - lo
    local = flat - lo[cidx]
    total = float((size[:, 0] * size[:, 1]).sum()) or 1.0
    # search the scale at which the shelves fit in the unit square
    scale = 0.9 / np.sqrt(total)
    for _ in range(60):
        pos, used = _shelves(size * scale, padding_uv)
        if used <= 1.0:
            break
        scale *= 0.97
    out = local * scale + pos[cidx]
    return out.reshape(corner_uv.shape)


def _shelves(size: np.ndarray, pad: float) -> tuple[np.ndarray, float]:
    """Place boxes on shelves of width 1, tallest first; returns positions and the height used.

    The loop runs over shelves (about sqrt(n) of them), each filled with one searchsorted on the
    running widths."""
    order = np.argsort(-size[:, 1], kind="stable")
    w = size[order, 0] + pad
    h = size[order, 1]
    csum = np.concatenate([[0.0], np.cumsum(w)])
    pos = np.zeros_like(size)
    y = pad
    i = 0
    n = len(order)
    while i < n:
        # boxes i..j-1 fit when pad + their padded widths <= 1 (at least one per shelf)
        j = max(i + 1, int(np.searchsorted(csum, csum[i] + 1.0 - pad, side="right")) - 1)
        j = min(j, n)
        xs = pad + csum[i:j] - csum[i]
        pos[order[i:j], 0] = xs
        pos[order[i:j], 1] = y
        y += h[i] + pad  # the shelf is as tall as its first (tallest) box
        i = j
    width = float((pos[:, 0] + size[:, 0]).max() + pad) if n else 0.0
    return pos, max(y, width if y <= pad else 0.0)


# -- statistics ----------------------------------------------------------------------------

def uv_stats(mesh: Mesh, *, resolution: int = 1024) -> dict:
    """Quality of a mesh's UVs.

    Returns chart_count, utilization (fraction of the map's texels covered), area and angle
    distortion (area-weighted means of max(s1 s2, 1/(s1 s2)) and s1/s2 over the singular
    values of each triangle's 3D-to-UV map, with UV area normalized to 3D area; 1 is
    perfect), L2 stretch (Sander et al.), flipped_triangles (UV orientation against the
    majority of their chart), overlapping_texels (covered by more than one triangle's
    interior), zero_area_uv_triangles.
    """
    from bakery.bake.texels import UVRaster

    tri = mesh.vertices[mesh.faces]
    uvt = mesh.uv[mesh.faces]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    d1, d2 = uvt[:, 1] - uvt[:, 0], uvt[:, 2] - uvt[:, 0]
    area3 = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
    area_uv_signed = 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    area_uv = np.abs(area_uv_signed)
    ok = (area3 > 0) & (area_uv > 0)
    # charts: faces sharing an edge by vertex index (vertices are split at UV seams)
    n_charts, chart = _edge_components(mesh.faces)
    pos = np.bincount(chart, weights=(area_uv_signed > 0) * area3, minlength=n_charts)
    neg = np.bincount(chart, weights=(area_uv_signed < 0) * area3, minlength=n_charts)
    majority_pos = pos >= neg
    flipped = ok & np.where(majority_pos[chart], area_uv_signed < 0, area_uv_signed > 0)
    # singular values of the 3D -> UV map with UV area scaled to 3D area
    s = np.sqrt(area3[ok].sum() / max(area_uv[ok].sum(), 1e-300)) if ok.any() else 1.0
    # orthonormal 2D frame of each triangle, then the 2x2 Jacobian J with J [x1 x2] = [d1 d2]
    l1 = np.linalg.norm(e1, axis=1)
    x1 = np.where(l1 > 0, l1, 1.0)
    ex = e1 / x1[:, None]
    x2 = np.einsum("ij,ij->i", e2, ex)
    y2 = 2 * area3 / x1
    with np.errstate(divide="ignore", invalid="ignore"):
        # J = [d1 d2] [[x1, x2], [0, y2]]^-1
        inv = np.stack([np.stack([1 / x1, -x2 / (x1 * y2)], -1), np.stack([np.zeros_like(x1), 1 / y2], -1)], 1)
        D = np.stack([d1, d2], axis=2) * s  # (F, 2, 2): columns d1, d2
        J = D @ inv
        sv = np.linalg.svd(np.where(ok[:, None, None], J, np.eye(2)), compute_uv=False)
    s1, s2 = sv[:, 0], np.maximum(sv[:, 1], 1e-300)
    w = area3 * ok
    wsum = w.sum() or 1.0
    area_dist = np.maximum(s1 * s2, 1 / (s1 * s2))
    stats = {
        "chart_count": int(n_charts),
        "area_distortion": float((w * area_dist).sum() / wsum),
        "angle_distortion": float((w * (s1 / s2)).sum() / wsum),
        "l2_stretch": float(np.sqrt((w * (s1 * s1 + s2 * s2) / 2).sum() / wsum)),
        "flipped_triangles": int(flipped.sum()),
        "zero_area_uv_triangles": int((area3 > 0).sum() - ok.sum()),
    }
    raster = UVRaster(uvt, resolution, resolution, max_samples=1 << 20)
    covered = 0
    overlapping = 0
    for band in raster.bands:
        tile = raster.rasterize(*band)
        covered += len(tile.texel)
        overlapping += tile.overlaps
    stats["utilization"] = covered / float(resolution * resolution)
    stats["overlapping_texels"] = int(overlapping)
    stats["stats_resolution"] = int(resolution)
    return stats


# -- entry point ---------------------------------------------------------------------------

def charts_side(mesh: Mesh, texels_per_unit: float) -> float:
    """The side in texels of a square as large as the mesh's surface at texels_per_unit: the
    least an atlas of that density can be."""
    area = 0.5 * float(face_normals(mesh.vertices, mesh.faces)[1].sum())
    return float(np.sqrt(max(area, 0.0)) * texels_per_unit)


def _sized(mesh: Mesh, options: UVOptions) -> UVOptions:
    """options with a resolution for an atlas of texels_per_unit when xatlas is not the one to
    size it: charts_side with 15 % spare for the packing's gaps, plus the padding (8 to 16384
    texels)."""
    side = charts_side(mesh, options.texels_per_unit)
    return dataclasses.replace(options, resolution=int(np.clip(np.ceil(1.15 * side) + 2 * options.padding, 8, 16384)))


def parameterize(mesh: Mesh, options: UVOptions) -> tuple[Mesh, dict]:
    """UVs for a mesh by the chosen method. Returns the mesh (vertices split at seams) and a
    dict of what was done: method used, xatlas info, fallback reason if any."""
    info: dict = {"method": options.method.value}
    if not options.resolution and not options.texels_per_unit > 0:
        raise ValueError("UVOptions: resolution 0 (the atlas's own size) needs texels_per_unit")
    if not options.resolution and options.method is not UVMethod.XATLAS:
        options = _sized(mesh, options)
        info["atlas_size"] = options.resolution
    if options.method is UVMethod.XATLAS:
        try:
            vmap, faces, uv, xinfo = xatlas_charts(
                mesh.vertices, mesh.faces, mesh.normals, resolution=options.resolution, padding=options.padding,
                texels_per_unit=options.texels_per_unit, timeout=options.timeout)
        except XatlasFailed as exc:
            log.info("%s; falling back to box projection", exc)
            info.update(method="box", fallback_from="xatlas", fallback_reason=str(exc))
            if not options.resolution:
                options = _sized(mesh, options)
                info["atlas_size"] = options.resolution
            return make_overlap_free(box(mesh, padding_uv=options.padding / float(options.resolution)), options, info)
        info.update(xinfo)
        if not options.resolution:
            options = dataclasses.replace(options, resolution=int(xinfo["atlas_size"]))
        out = dataclasses.replace(mesh, vertices=mesh.vertices[vmap], faces=faces,
                                  normals=None if mesh.normals is None else mesh.normals[vmap], uv=uv, tangents=None,
                                  uv1=None if mesh.uv1 is None else mesh.uv1[vmap])
        return make_overlap_free(out, options, info)
    pad_uv = options.padding / float(options.resolution)
    if options.method is UVMethod.PLANAR:
        return planar(mesh, margin=pad_uv), info
    if options.method is UVMethod.CYLINDRICAL:
        return cylindrical(mesh, margin=pad_uv), info
    if options.method is UVMethod.SPHERICAL:
        return spherical(mesh, margin=pad_uv), info
    return make_overlap_free(box(mesh, padding_uv=pad_uv), options, info)


def make_overlap_free(mesh: Mesh, options: UVOptions, info: dict | None = None) -> tuple[Mesh, dict]:
    """Chart-based UVs must not overlap: triangles that do (slivers xatlas folded, box charts that
    fold over themselves, collapses that moved a chart boundary) get charts of their own and the
    atlas is packed anew, until no texel of the bake resolution is covered twice. Where xatlas
    cannot pack (it crashed), every triangle is laid out on its own instead."""
    info = dict(info or {})
    repacks = []
    for _ in range(4):  # packing anew can fold another sliver: repeat until clean
        if not overlapping_faces(mesh, options.resolution).size:
            break
        mesh, rinfo = detach_and_repack(mesh, options)
        repacks.append(rinfo)
        if "repack_failed" in rinfo:
            mesh = per_triangle(mesh, padding_uv=options.padding / float(options.resolution))
            info["method"] = info.get("method", "") + "+per-triangle"
            break
    if repacks:
        info["repack"] = repacks
    return mesh, info
