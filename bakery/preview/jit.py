"""The rasterizer's inner loops compiled with numba (cached on disk after the first run), for
render's banded path; the numpy code they replace (raster.rasterize, shade, render's numpy
passes) is their reference and runs with BAKERY_NO_JIT=1.

`scan_rows` is raster.rasterize's scanline loop and z-buffer for a band of rows, in parallel:
the same spans from the same edge functions (texels._spans, evaluated per triangle and row in
the same order of operations), the same barycentrics along a run (first + offset * step,
clamped, renormalized), the nearest fragment winning with ties to the lower triangle, and the
same perspective correction; so its fragments equal the numpy path's (tested). With it run
`screen_inside` (the screen setup), `compact`, `lod_at`, `trilinear` and `shade_frame1` or
`shade` + `frame_k`, each following the numpy code operation for operation.
"""

from __future__ import annotations

import math

import numpy as np

from bakery.preview.cube import FACES as _FACES

try:  # numba is a dependency; without it (an odd platform) the numpy path runs
    from numba import get_num_threads, njit, prange
except ImportError:  # pragma: no cover
    njit = None
    prange = range

_BLOCK = 4096  # fragments per parallel block

EDGE_EPS = 1e-9  # texels._EDGE_EPS


def threads() -> int:
    """The compiled loops' thread count (numba's), for the kernels that deal out work in turn."""
    return get_num_threads()


def available() -> bool:
    return njit is not None


def enabled() -> bool:
    """Whether the compiled loops run: numba is there and BAKERY_NO_JIT is not set (which runs
    the numpy code they replace, their reference)."""
    import os

    return njit is not None and not os.environ.get("BAKERY_NO_JIT")


def cached() -> bool | None:
    """Whether the compiled loops a frame uses are in numba's disk cache (else the first frame
    compiles them, about 25 s): True, False, or None when that cannot be told."""
    if not enabled():
        return True
    try:
        return bool(scan_rows._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - numba's cache layout is its own; not knowing is fine
        return None


def _box(lo, hi, n):
    """texels.TriangleScanner's sample range of [lo, hi] on an n-sample axis: J from
    ceil(lo - 0.5) to floor(hi - 0.5), clipped (NaN: empty)."""
    a = np.ceil(lo - 0.5)
    b = np.floor(hi - 0.5)
    a = float(n) if math.isnan(a) else a
    b = -1.0 if math.isnan(b) else b
    return int(min(max(a, 0.0), float(n))), int(min(max(b, -1.0), float(n - 1)))


def _tri_boxes(pix, H, W):
    """Each triangle's sample box (rows imin..imax, columns jmin..jmax) and doubled signed
    area, as texels.TriangleScanner finds them."""
    n_tri = pix.shape[0]
    area = np.empty(n_tri)
    jmin = np.empty(n_tri, np.int64)
    jmax = np.empty(n_tri, np.int64)
    imin = np.empty(n_tri, np.int64)
    imax = np.empty(n_tri, np.int64)
    for t in range(n_tri):
        x0, x1, x2 = pix[t, 0, 0], pix[t, 1, 0], pix[t, 2, 0]
        y0, y1, y2 = pix[t, 0, 1], pix[t, 1, 1], pix[t, 2, 1]
        jmin[t], jmax[t] = _box(min(x0, min(x1, x2)), max(x0, max(x1, x2)), W)
        imin[t], imax[t] = _box(min(y0, min(y1, y2)), max(y0, max(y1, y2)), H)
        area[t] = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    return area, jmin, jmax, imin, imax


def _scan_row(t, I, row, pix, A, jmin, jmax, z, w, pbary, n_whole, parent, face, depth, bary):
    """Triangle t's span on sample row I into the z-buffer (pixel index row + column): the
    span from the edge functions (texels._spans), barycentrics along it (first + offset *
    step, clamped, renormalized), the nearest fragment winning with ties to the lower
    triangle, then the perspective-correct barycentrics in the parent triangle."""
    p0x, p0y = pix[t, 0, 0], pix[t, 0, 1]
    e1x, e1y = pix[t, 1, 0] - p0x, pix[t, 1, 1] - p0y
    e2x, e2y = pix[t, 2, 0] - p0x, pix[t, 2, 1] - p0y
    s1 = e2y / A
    s2 = -e1y / A
    sl0, sl1, sl2 = -(s1 + s2), s1, s2
    dy = (I + 0.5) - p0y
    b1 = -dy * e2x / A
    b2 = dy * e1x / A
    ba0, ba1, ba2 = 1.0 - b1 - b2, b1, b2
    lo, hi = -np.inf, np.inf
    for c in range(3):
        a = sl0 if c == 0 else (sl1 if c == 1 else sl2)
        b = ba0 if c == 0 else (ba1 if c == 1 else ba2)
        if a > 0:
            bound = (-EDGE_EPS - b) / a
            lo = bound if (bound > lo or math.isnan(bound)) else lo
        elif a < 0:
            bound = (-EDGE_EPS - b) / a
            hi = bound if (bound < hi or math.isnan(bound)) else hi
        elif b < -EDGE_EPS:
            hi = -np.inf
    x = p0x + lo - 0.5
    m = jmin - 1.0
    j0f = np.ceil(x if x > m else m) if not math.isnan(x) else math.nan
    x = p0x + hi - 0.5
    m = jmax + 1.0
    j1f = np.floor(x if x < m else m) if not math.isnan(x) else math.nan
    if math.isnan(j0f) or j0f == np.inf:
        j0f = 1.0
    elif j0f == -np.inf:
        j0f = 0.0
    if math.isnan(j1f) or j1f == np.inf:
        j1f = 0.0
    elif j1f == -np.inf:
        j1f = -1.0
    j0 = max(int(j0f), jmin)
    j1 = min(int(j1f), jmax)
    if j1 < j0:
        return
    dx = (j0 + 0.5) - p0x
    f0, f1, f2 = ba0 + sl0 * dx, ba1 + sl1 * dx, ba2 + sl2 * dx
    for k in range(j1 - j0 + 1):
        q0 = min(max(f0 + k * sl0, 0.0), 1.0)
        q1 = min(max(f1 + k * sl1, 0.0), 1.0)
        q2 = min(max(f2 + k * sl2, 0.0), 1.0)
        s = q0 + q1 + q2
        q0, q1, q2 = q0 / s, q1 / s, q2 / s
        zf = q0 * z[t, 0] + q1 * z[t, 1] + q2 * z[t, 2]
        px = row + j0 + k
        # ties to the lower triangle: the triangles come in ascending order, so a tie with a
        # drawn pixel keeps it (and an empty pixel takes a fragment at depth inf)
        if zf < depth[px] or (zf == depth[px] and face[px] < 0):
            depth[px] = zf
            r0, r1, r2 = q0 / w[t, 0], q1 / w[t, 1], q2 / w[t, 2]
            s = r0 + r1 + r2
            r0, r1, r2 = r0 / s, r1 / s, r2 / s
            face[px] = parent[t]
            if t < n_whole:  # an unclipped triangle: its corners are its parent's (pbary the identity)
                bary[px, 0], bary[px, 1], bary[px, 2] = r0, r1, r2
            else:
                u = t - n_whole
                for j in range(3):
                    bary[px, j] = r0 * pbary[u, 0, j] + r1 * pbary[u, 1, j] + r2 * pbary[u, 2, j]


_ROWS_PER_TASK = 8  # scan_rows: sample rows per parallel task


def _scan_rows(pix, area, jmin, jmax, imin, imax, sel, z, w, pbary, n_whole, parent, r0, r1, W, face, depth, bary,
               corners, uv, nthr):
    """raster.rasterize's scan and z-buffer on sample rows r0..r1-1 only, of the triangles sel
    (ascending: the usable ones that reach these rows), into the given buffers (reset here;
    pixel (I, j) at (I - r0) * W + j); and the UV image of those rows into uv (render's uv_img: the UV columns
    of the corner table interpolated, 0 where nothing was drawn). The rows are cut into tasks of
    _ROWS_PER_TASK, each with the list of the triangles that reach it (in ascending order), and
    the tasks run in parallel: rows are independent, so these are rasterize's fragments."""
    R = _ROWS_PER_TASK
    n_task = (r1 - r0 + R - 1) // R
    count = np.zeros(n_task + 1, np.int64)
    for k in range(sel.size):
        t = sel[k]
        lo, hi = max(imin[t], r0), min(imax[t], r1 - 1)
        if hi >= lo:
            for task in range((lo - r0) // R, (hi - r0) // R + 1):
                count[task + 1] += 1
    for task in range(n_task):
        count[task + 1] += count[task]
    fill = count[:-1].copy()
    lists = np.empty(count[n_task], np.int64)
    for k in range(sel.size):
        t = sel[k]
        lo, hi = max(imin[t], r0), min(imax[t], r1 - 1)
        if hi >= lo:
            for task in range((lo - r0) // R, (hi - r0) // R + 1):
                lists[fill[task]] = t
                fill[task] += 1
    # nthr: numba.get_num_threads(); the tasks are dealt out in turn, so that each thread gets
    # empty and full rows alike
    for th in prange(nthr):
        for task in range(th, n_task, nthr):
            a = r0 + task * R
            b = min(r1, a + R)
            for p in range((a - r0) * W, (b - r0) * W):
                face[p] = -1
                depth[p] = np.inf  # (bary is read only where a fragment was drawn)
            for k in range(count[task], count[task + 1]):
                t = lists[k]
                for I in range(max(imin[t], a), min(imax[t], b - 1) + 1):
                    _scan_row(t, I, (I - r0) * W, pix, area[t], jmin[t], jmax[t], z, w, pbary, n_whole, parent, face,
                              depth, bary)
            for p in range((a - r0) * W, (b - r0) * W):  # the UV image (render's uv_img): 0 where empty
                f = face[p]
                for c in range(2):
                    uv[p, c] = 0.0 if f < 0 else (bary[p, 0] * corners[f, 0, 6 + c] + bary[p, 1] * corners[f, 1, 6 + c]
                                                  + bary[p, 2] * corners[f, 2, 6 + c])


_BIG = np.finfo(np.float64).max


def _unnan(x):
    """np.nan_to_num of one value: NaN 0, +-inf the largest finite float64."""
    if math.isnan(x):
        return 0.0
    if x == np.inf:
        return _BIG
    if x == -np.inf:
        return -_BIG
    return x


def _screen_inside(clip, faces, W, H, cull, eps):
    """raster.to_screen for the triangles wholly in front of the near plane (clip_near's
    `keep`: every corner z + w >= 0 and w > eps), in face order: their pixel coordinates
    (NaN and inf as np.nan_to_num makes them), usable, NDC depth, clip w and parent; and the
    faces that need clipping. The same operations as the numpy code's, value by value."""
    F = faces.shape[0]
    keep = np.empty(F, np.bool_)
    for i in prange(F):
        ok = True
        for c in range(3):
            v = faces[i, c]
            if not (clip[v, 2] + clip[v, 3] >= 0 and clip[v, 3] > eps):
                ok = False
        keep[i] = ok
    n = 0
    for i in range(F):
        n += keep[i]
    parent = np.empty(n, np.int64)
    k = 0
    for i in range(F):
        if keep[i]:
            parent[k] = i
            k += 1
    pix = np.empty((n, 3, 2))
    z = np.empty((n, 3))
    w = np.empty((n, 3))
    usable = np.empty(n, np.bool_)
    for t in prange(n):
        ok = True
        for c in range(3):
            v = faces[parent[t], c]
            wc = clip[v, 3]
            x = ((clip[v, 0] / wc) + 1) * 0.5 * W
            y = (1 - (clip[v, 1] / wc)) * 0.5 * H
            ok = ok and np.isfinite(x) and np.isfinite(y)
            pix[t, c, 0], pix[t, c, 1] = x, y
            z[t, c] = clip[v, 2] / wc
            w[t, c] = wc
        if cull:
            x0, x1, x2 = pix[t, 0, 0], pix[t, 1, 0], pix[t, 2, 0]
            y0, y1, y2 = pix[t, 0, 1], pix[t, 1, 1], pix[t, 2, 1]
            ok = ok and ((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)) < 0
        usable[t] = ok
        for c in range(3):
            pix[t, c, 0], pix[t, c, 1] = _unnan(pix[t, c, 0]), _unnan(pix[t, c, 1])
    rest = np.flatnonzero(~keep)
    return pix, usable, z, w, parent, rest


def _compact(face, bary, uv, s0, s1):
    """The drawn samples among s0..s1-1 of a band: their indices (from s0), triangles,
    barycentrics and UVs, in order (np.flatnonzero and fancy indexing, in parallel blocks)."""
    n = s1 - s0
    n_blk = (n + _BLOCK - 1) // _BLOCK
    count = np.zeros(n_blk + 1, np.int64)
    for blk in prange(n_blk):
        c = 0
        for i in range(s0 + blk * _BLOCK, s0 + min(n, (blk + 1) * _BLOCK)):
            if face[i] >= 0:
                c += 1
        count[blk + 1] = c
    for blk in range(n_blk):
        count[blk + 1] += count[blk]
    m = count[n_blk]
    on = np.empty(m, np.int64)
    f = np.empty(m, np.int64)
    b = np.empty((m, 3))
    u = np.empty((m, 2))
    for blk in prange(n_blk):
        k = count[blk]
        for i in range(s0 + blk * _BLOCK, s0 + min(n, (blk + 1) * _BLOCK)):
            if face[i] >= 0:
                on[k] = i - s0
                f[k] = face[i]
                b[k, 0], b[k, 1], b[k, 2] = bary[i, 0], bary[i, 1], bary[i, 2]
                u[k, 0], u[k, 1] = uv[i, 0], uv[i, 1]
                k += 1
    return on, f, b, u


if njit is not None:
    _box = njit(cache=True, nogil=True, inline="always")(_box)
    _scan_row = njit(cache=True, nogil=True, inline="always")(_scan_row)
    _tri_boxes = njit(cache=True, nogil=True)(_tri_boxes)
tri_boxes = _tri_boxes if njit is not None else None
scan_rows = njit(cache=True, nogil=True, parallel=True)(_scan_rows) if njit is not None else None
compact = njit(cache=True, nogil=True, parallel=True)(_compact) if njit is not None else None
if njit is not None:
    _unnan = njit(cache=True, nogil=True, inline="always")(_unnan)
screen_inside = njit(cache=True, nogil=True, parallel=True)(_screen_inside) if njit is not None else None


def _taps(u, v, H, W, off):
    """sampling._bilinear_flat's four texels and weights for wrapped coordinates u, v in [0, 1)
    of an H x W image stored flat from `off`: rows r0, r1 (flat offsets of the two texel rows),
    columns c0, c1 (repeat addressing), and the float32 weights fx, fy."""
    x = np.float32(u * W - 0.5)
    y = np.float32(v * H - 0.5)
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = np.float32(x - x0)
    fy = np.float32(y - y0)
    ix, iy = int(x0), int(y0)
    c0 = W - 1 if ix < 0 else ix
    c1 = 0 if ix + 1 >= W else ix + 1
    ya = H - 1 if iy < 0 else iy
    yb = 0 if iy + 1 >= H else iy + 1
    return off + ya * W, off + yb * W, c0, c1, fx, fy


if njit is not None:
    _taps = njit(cache=True, nogil=True, inline="always")(_taps)


def _trilinear(flat, h, w, offset, n_levels, uv, lod, use_lod):
    """sampling.sample_trilinear on a MipAtlas, per lookup, in the same arithmetic: coordinates
    in float32, bilinear weights and texels in float32, the levels mixed in float64."""
    n = uv.shape[0]
    C = flat.shape[1]
    out = np.empty((n, C))
    one = np.float32(1.0)
    for i in prange(n):
        if use_lod:
            d = min(max(lod[i], 0.0), n_levels - 1.0)
            lo = int(np.floor(d))
            hi = min(lo + 1, n_levels - 1)
            frac = d - lo
        else:
            lo, hi, frac = 0, 0, 0.0
        u = uv[i, 0] - np.floor(uv[i, 0])
        v = 1.0 - uv[i, 1]
        v = v - np.floor(v)
        for side in range(2):
            lvl = lo if side == 0 else hi
            if side == 1 and not frac > 0:
                break
            r0, r1, c0, c1, fx, fy = _taps(u, v, h[lvl], w[lvl], offset[lvl])
            for c in range(C):
                top = flat[r0 + c0, c] * (one - fx) + flat[r0 + c1, c] * fx
                bot = flat[r1 + c0, c] * (one - fx) + flat[r1 + c1, c] * fx
                val = top * (one - fy) + bot * fy
                if side == 0:
                    out[i, c] = val
                else:
                    out[i, c] = out[i, c] * (1 - frac) + val * frac
    return out


trilinear = njit(cache=True, nogil=True, parallel=True)(_trilinear) if njit is not None else None


def _shade(corners, face, bary, has_tex_normal, tex_normal, color, color32, eye, light_pos, light_int, ambient,
           diffuse, specular, shininess, face_normals, lit, scal, deriv, env, env_dims, reflect, sflags):
    """One pass per fragment of render's shading: interpolate the corner attributes (P | N | UV |
    T | sign | RGB ...), normalize N, decode the normal map sample with the per-pixel frame, tilt
    it by the bump map, face the viewer, Phong with the colour of a map, a constant or the
    vertices, the AO map scaling the ambient term and the light map replacing the lights'
    diffuse term, then the cube-map reflection. scal (n, 4): the AO and light-map samples and the
    height's UV derivatives hu, hv; deriv (F, 2, 3): each triangle's dP/du and dP/dv; env, env_dims
    (6, 3): the six float32 RGB faces stored flat, each face's height, width and offset; reflect:
    its weight; sflags: has AO, AO sampled in float32, has a light map, it in float32, the vertex
    colours' column in the corner table (-1: none), has a bump map, reflects. Returns (rgb (n, 3)
    linear, n (n, 3), depth (n,)). Normals and depths equal the numpy passes' to the bit; of the float64 colours,
    about 1 in 1000 differs in its last bit where the specular power is taken (numpy's vectorized
    pow against libm's), which no float32 frame has shown."""
    n_px = face.shape[0]
    k = corners.shape[2]
    rgb = np.empty((n_px, 3))
    nrm = np.empty((n_px, 3))
    depth = np.empty(n_px)
    for blk in prange((n_px + _BLOCK - 1) // _BLOCK):
        a = np.empty(k)
        for i in range(blk * _BLOCK, min(n_px, (blk + 1) * _BLOCK)):
            _shade_one(i, a, corners, face, bary, has_tex_normal, tex_normal, color, color32, eye, light_pos,
                       light_int, ambient, diffuse, specular, shininess, face_normals, lit, scal, deriv, env,
                       env_dims, reflect, sflags, rgb, nrm, depth, i)
    return rgb, nrm, depth


def _shade_one(i, a, corners, face, bary, has_tex_normal, tex_normal, color, color32, eye, light_pos, light_int,
               ambient, diffuse, specular, shininess, face_normals, lit, scal, deriv, env, env_dims, reflect, sflags,
               rgb, nrm, depth, o):
    k = corners.shape[2]
    f = face[i]
    for c in range(k):
        a[c] = bary[i, 0] * corners[f, 0, c] + bary[i, 1] * corners[f, 1, c] + bary[i, 2] * corners[f, 2, c]
    px, py, pz = a[0], a[1], a[2]
    dx, dy, dz = px - eye[0], py - eye[1], pz - eye[2]
    depth[o] = math.sqrt(dx * dx + dy * dy + dz * dz)
    Nx, Ny, Nz = a[3], a[4], a[5]
    nl = math.sqrt(Nx * Nx + Ny * Ny + Nz * Nz)
    if nl > 1e-12:
        nx, ny, nz = Nx / nl, Ny / nl, Nz / nl
    else:
        nx, ny, nz = face_normals[f, 0], face_normals[f, 1], face_normals[f, 2]
    if has_tex_normal:
        # bake.decode: B = sign cross(N, T); v = c.x T + c.y B + c.z N (N, T unnormalized)
        Tx, Ty, Tz = a[8], a[9], a[10]
        s = 1.0 if a[11] >= 0 else -1.0
        Bx = s * (Ny * Tz - Nz * Ty)
        By = s * (Nz * Tx - Nx * Tz)
        Bz = s * (Nx * Ty - Ny * Tx)
        c0, c1, c2 = tex_normal[i, 0], tex_normal[i, 1], tex_normal[i, 2]
        vx = c0 * Tx + c1 * Bx + c2 * Nx
        vy = c0 * Ty + c1 * By + c2 * Ny
        vz = c0 * Tz + c1 * Bz + c2 * Nz
        ln = math.sqrt(vx * vx + vy * vy + vz * vz)
        if not ln > 0:
            ln = 1.0
        nx, ny, nz = vx / ln, vy / ln, vz / ln
    if sflags[5]:  # a bump map: shade.bump_normal with the height's UV derivatives scal[i, 2:4]
        pux, puy, puz = deriv[f, 0, 0], deriv[f, 0, 1], deriv[f, 0, 2]
        pvx, pvy, pvz = deriv[f, 1, 0], deriv[f, 1, 1], deriv[f, 1, 2]
        cx, cy, cz = puy * pvz - puz * pvy, puz * pvx - pux * pvz, pux * pvy - puy * pvx
        area = math.sqrt(cx * cx + cy * cy + cz * cz)
        if not area > 0:
            area = 1.0
        hu, hv = scal[i, 2], scal[i, 3]
        ax, ay, az = ny * pvz - nz * pvy, nz * pvx - nx * pvz, nx * pvy - ny * pvx  # n x Pv
        bx, by, bz = puy * nz - puz * ny, puz * nx - pux * nz, pux * ny - puy * nx  # Pu x n
        qx = nx + (hu * ax + hv * bx) / area
        qy = ny + (hu * ay + hv * by) / area
        qz = nz + (hu * az + hv * bz) / area
        ln = math.sqrt(qx * qx + qy * qy + qz * qz)
        nx, ny, nz = qx / ln, qy / ln, qz / ln
    # two-sided: seen from behind, shade the side the viewer sees
    fx, fy, fz = face_normals[f, 0], face_normals[f, 1], face_normals[f, 2]
    # the dot products numpy takes with einsum("ij,ij->i") are summed in its order, (x0 y0 +
    # x2 y2) + x1 y1 (its two-lane loop); norms (np.linalg.norm) and interpolation left to right
    if (fx * (eye[0] - px) + fz * (eye[2] - pz)) + fy * (eye[1] - py) < 0:
        nx, ny, nz = -nx, -ny, -nz
    nrm[o, 0], nrm[o, 1], nrm[o, 2] = nx, ny, nz
    col = sflags[4]
    if col >= 0:  # vertex colours, interpolated with the rest
        cr, cg, cb = a[col], a[col + 1], a[col + 2]
    else:
        cr, cg, cb = color[i, 0], color[i, 1], color[i, 2]
    if not lit:
        rgb[o, 0], rgb[o, 1], rgb[o, 2] = cr, cg, cb
        return
    vx, vy, vz = eye[0] - px, eye[1] - py, eye[2] - pz
    vl = max(math.sqrt(vx * vx + vy * vy + vz * vz), 1e-300)
    vx, vy, vz = vx / vl, vy / vl, vz / vl
    has_ao, ao32, has_light, light32 = sflags[0] != 0, sflags[1] != 0, sflags[2] != 0, sflags[3] != 0
    ao, irr = scal[i, 0], scal[i, 1]
    o0 = _unlit_terms(cr, color32, ambient, diffuse, has_ao, ao32, ao, has_light, light32, irr)
    o1 = _unlit_terms(cg, color32, ambient, diffuse, has_ao, ao32, ao, has_light, light32, irr)
    o2 = _unlit_terms(cb, color32, ambient, diffuse, has_ao, ao32, ao, has_light, light32, irr)
    if has_light:  # the light map replaces the lights' diffuse term (phong's 0.0 + specular)
        dr = dg = db = 0.0
    elif color32:
        fd = np.float32(diffuse)
        dr = np.float64(fd * np.float32(cr))
        dg = np.float64(fd * np.float32(cg))
        db = np.float64(fd * np.float32(cb))
    else:
        dr, dg, db = diffuse * cr, diffuse * cg, diffuse * cb
    for j in range(light_pos.shape[0]):
        Lx, Ly, Lz = light_pos[j, 0] - px, light_pos[j, 1] - py, light_pos[j, 2] - pz
        s2 = max((Lx * Lx + Lz * Lz) + Ly * Ly, 1e-300)
        sq = math.sqrt(s2)
        Lx, Ly, Lz = Lx / sq, Ly / sq, Lz / sq
        ndl = max((nx * Lx + nz * Lz) + ny * Ly, 0.0)
        rx, ry, rz = 2 * ndl * nx - Lx, 2 * ndl * ny - Ly, 2 * ndl * nz - Lz
        spec = max((vx * rx + vz * rz) + vy * ry, 0.0) ** shininess if ndl > 0 else 0.0
        w = light_int[j] / s2
        if has_light:
            o0 = o0 + w * (0.0 + specular * spec)
            o1 = o1 + w * (0.0 + specular * spec)
            o2 = o2 + w * (0.0 + specular * spec)
        else:
            o0 = o0 + w * (dr * ndl + specular * spec)
            o1 = o1 + w * (dg * ndl + specular * spec)
            o2 = o2 + w * (db * ndl + specular * spec)
    if sflags[6]:  # render's cube-map reflection: rgb (1 - k) + k cube_lookup(env, 2 (n.v) n - v)
        wx, wy, wz = eye[0] - px, eye[1] - py, eye[2] - pz
        wl = math.sqrt(wx * wx + wy * wy + wz * wz)
        wx, wy, wz = wx / wl, wy / wl, wz / wl
        d = (nx * wx + nz * wz) + ny * wy
        e0, e1, e2 = _cube_lookup(env, env_dims, 2 * d * nx - wx, 2 * d * ny - wy, 2 * d * nz - wz)
        o0 = o0 * (1 - reflect) + reflect * e0
        o1 = o1 * (1 - reflect) + reflect * e1
        o2 = o2 * (1 - reflect) + reflect * e2
    rgb[o, 0], rgb[o, 1], rgb[o, 2] = o0, o1, o2


def _bilinear3(flat, H, W, off, uu, vv):
    """sampling.sample_bilinear of one lookup in an (H, W, 3) float32 image stored flat from
    `off`, in its arithmetic (float32 coordinates, weights and texels): three float32 values."""
    one = np.float32(1.0)
    u = uu - np.floor(uu)
    v = 1.0 - vv
    v = v - np.floor(v)
    r0, r1, c0, c1, fx, fy = _taps(u, v, H, W, off)
    out = np.empty(3, np.float32)
    for c in range(3):
        top = flat[r0 + c0, c] * (one - fx) + flat[r0 + c1, c] * fx
        bot = flat[r1 + c0, c] * (one - fx) + flat[r1 + c1, c] * fx
        out[c] = top * (one - fy) + bot * fy
    return out[0], out[1], out[2]


# shade._FACES as a table: per cube face (+X, -X, +Y, -Y, +Z, -Z) its axis, the s axis and sign,
# the t axis and sign
_CUBE = np.array([[ax, sa, ss, ta, ts] for ax, _, (sa, ss), (ta, ts) in _FACES], np.int64)


def _clip(x, lo, hi):
    """np.clip of one value (NaN stays NaN)."""
    if math.isnan(x):
        return x
    return min(max(x, lo), hi)


def _cube_lookup(env, env_dims, dx, dy, dz):
    """shade.cube_lookup of one direction: the face of its largest component (the first on a
    tie, as argmax), the other two divided by it to the face's UV (clamped half a texel inside),
    a bilinear lookup; as float64 values of the float32 results."""
    d = (dx, dy, dz)
    ad0, ad1, ad2 = abs(dx), abs(dy), abs(dz)
    major = 0
    if ad1 > ad0:
        major = 1
    if ad2 > max(ad0, ad1):
        major = 2
    dm = dx if major == 0 else (dy if major == 1 else dz)
    f = major * 2 + (0 if dm > 0 else 1)
    m = ad0 if major == 0 else (ad1 if major == 1 else ad2)
    sa, ss, ta, ts = _CUBE[f, 1], _CUBE[f, 2], _CUBE[f, 3], _CUBE[f, 4]
    sc = ss * d[sa] / m
    tc = ts * d[ta] / m
    H, W, off = env_dims[f, 0], env_dims[f, 1], env_dims[f, 2]
    lo, hi = 0.5 / W, 1 - 0.5 / W
    uu = _clip((sc + 1) / 2, lo, hi)
    vv = _clip(1 - (tc + 1) / 2, lo, hi)
    r, g, b = _bilinear3(env, H, W, off, uu, vv)
    return np.float64(r), np.float64(g), np.float64(b)


def _unlit_terms(c, color32, ambient, diffuse, has_ao, ao32, ao, has_light, light32, irr):
    """phong's terms before the lights, for one channel c, in numpy's dtypes: ambient * c (times
    the AO sample), plus diffuse * c times the light-map sample. With a float32 colour each
    product stays float32 while its other factor is float32 too (a map sampled at one mip
    level), as numpy computes float32 arrays; else float64."""
    if not color32:
        t = ambient * c
        if has_ao:
            t = t * ao
        if has_light:
            t = t + diffuse * c * irr
        return t
    amb32 = np.float32(ambient) * np.float32(c)
    amb64 = np.float64(amb32)
    amb_is32 = True
    if has_ao:
        if ao32:
            amb32 = amb32 * np.float32(ao)
            amb64 = np.float64(amb32)
        else:
            amb64 = amb64 * ao
            amb_is32 = False
    if not has_light:
        return amb64
    d32 = np.float32(diffuse) * np.float32(c)
    d64 = np.float64(d32)
    if light32:
        d32 = d32 * np.float32(irr)
        d64 = np.float64(d32)
        if amb_is32:
            return np.float64(amb32 + d32)
    else:
        d64 = d64 * irr
    return amb64 + d64


if njit is not None:
    _bilinear3 = njit(cache=True, nogil=True)(_bilinear3)
    _clip = njit(cache=True, nogil=True, inline="always")(_clip)
    _cube_lookup = njit(cache=True, nogil=True)(_cube_lookup)
    _unlit_terms = njit(cache=True, nogil=True, inline="always")(_unlit_terms)
    _shade_one = njit(cache=True, nogil=True, inline="always")(_shade_one)
shade = njit(cache=True, nogil=True, parallel=True)(_shade) if njit is not None else None


def _srgb32(v):
    """mips.linear_to_srgb of one value, as float32."""
    v = min(max(v, 0.0), 1.0)
    return np.float32(v * 12.92 if v <= 0.0031308 else 1.055 * v ** (1 / 2.4) - 0.055)


def _shade_frame1(corners, face, bary, has_tex_normal, tex_normal, color, color32, eye, light_pos, light_int, ambient,
                  diffuse, specular, shininess, face_normals, lit, scal, deriv, env, env_dims, reflect, sflags, on, mip,
                  background, image, normal, dep, lvl):
    """shade and frame1 in one pass, into a band of the frame's arrays (image (n, 3), normal
    (n, 3), dep, lvl (n,), float32; the fragments at the band's samples `on`): the background
    and zero AOVs where nothing was drawn, else each fragment's shading to sRGB, its normal,
    depth and mip level; the values shade then frame1 give."""
    n = image.shape[0]
    bg = np.empty(3, np.float32)
    for c in range(3):
        bg[c] = _srgb32(background[c])
    for p in prange(n):
        for c in range(3):
            image[p, c] = bg[c]
            normal[p, c] = 0.0
        dep[p] = 0.0
        lvl[p] = 0.0
    n_px = face.shape[0]
    k = corners.shape[2]
    for blk in prange((n_px + _BLOCK - 1) // _BLOCK):
        a = np.empty(k)
        rgb = np.empty((1, 3))
        nrm = np.empty((1, 3))
        d = np.empty(1)
        for i in range(blk * _BLOCK, min(n_px, (blk + 1) * _BLOCK)):
            _shade_one(i, a, corners, face, bary, has_tex_normal, tex_normal, color, color32, eye, light_pos,
                       light_int, ambient, diffuse, specular, shininess, face_normals, lit, scal, deriv, env,
                       env_dims, reflect, sflags, rgb, nrm, d, 0)
            p = on[i]
            for c in range(3):
                image[p, c] = _srgb32(rgb[0, c])
                normal[p, c] = np.float32(nrm[0, c])
            dep[p] = np.float32(d[0])
            lvl[p] = np.float32(mip[i])


def _footprint(uv, face, H, W, tex_h, tex_w, nthr):
    """shade.lod_from_uv's texel footprint per sample of an H x W image (flat uv (H*W, 2), face
    (H*W,)), in the same arithmetic: the UV step to the next sample on the same triangle along
    the row (forward, else backward) and along the column, the larger of the two known; then
    the smallest known footprint of the neighbours where neither is (twice: all candidates
    before any fill). Returns (rho, known), both (H*W,)."""
    sw, sh = float(tex_w), float(tex_h)
    rho = np.zeros(H * W)
    known = np.zeros(H * W, np.bool_)
    # nthr: numba.get_num_threads(); the rows are dealt out in turn, so that each thread gets
    # empty and full rows alike
    for th in prange(nthr):
        for i in range(th, H, nthr):
            for j in range(W):
                p = i * W + j
                f = face[p]
                if f < 0:
                    continue
                kx = ky = False
                sx = sy = 0.0
                q = -1
                if j + 1 < W and face[p + 1] == f:
                    q, r = p, p + 1
                elif j > 0 and face[p - 1] == f:
                    q, r = p - 1, p
                if q >= 0:
                    a = (uv[r, 0] - uv[q, 0]) * sw
                    b = (uv[r, 1] - uv[q, 1]) * sh
                    sx, kx = math.sqrt(a * a + b * b), True
                q = -1
                if i + 1 < H and face[p + W] == f:
                    q, r = p, p + W
                elif i > 0 and face[p - W] == f:
                    q, r = p - W, p
                if q >= 0:
                    a = (uv[r, 0] - uv[q, 0]) * sw
                    b = (uv[r, 1] - uv[q, 1]) * sh
                    sy, ky = math.sqrt(a * a + b * b), True
                if kx and ky:
                    rho[p] = max(sx, sy)
                elif kx:
                    rho[p] = sx
                else:
                    rho[p] = sy
                known[p] = kx or ky
    n_miss = 0
    for p in range(H * W):
        if face[p] >= 0 and not known[p]:
            n_miss += 1
    missing = np.empty(n_miss, np.int64)
    n_miss = 0
    for p in range(H * W):
        if face[p] >= 0 and not known[p]:
            missing[n_miss] = p
            n_miss += 1
    for _ in range(2):  # spread from the neighbours, twice (all candidates before any fill)
        if missing.size == 0:
            break
        cand = np.full(missing.size, np.inf)
        for m in range(missing.size):
            i, j = missing[m] // W, missing[m] % W
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                ii, jj = i + di, j + dj
                if 0 <= ii < H and 0 <= jj < W:
                    q = ii * W + jj
                    if known[q] and rho[q] < cand[m]:
                        cand[m] = rho[q]
        left = np.zeros(missing.size, np.bool_)
        for m in range(missing.size):
            if np.isfinite(cand[m]):
                rho[missing[m]] = cand[m]
                known[missing[m]] = True
            else:
                left[m] = True
        missing = missing[left]
    return rho, known


def _lod_at(uv, face, H, W, tex_h, tex_w, s0, on, nthr):
    """_lod of an H x W window of samples (flat uv, face), at the samples s0 + on only."""
    rho, known = _footprint(uv, face, H, W, tex_h, tex_w, nthr)
    out = np.empty(on.size)
    for k in prange(on.size):
        p = s0 + on[k]
        out[k] = np.log2(max(rho[p] if known[p] else 1.0, 1.0))
    return out


if njit is not None:
    _srgb32 = njit(cache=True, nogil=True, inline="always")(_srgb32)
shade_frame1 = njit(cache=True, nogil=True, parallel=True)(_shade_frame1) if njit is not None else None
if njit is not None:
    _footprint = njit(cache=True, nogil=True, parallel=True)(_footprint)
lod_at = njit(cache=True, nogil=True, parallel=True)(_lod_at) if njit is not None else None


def _frame_k(rgb, nrm, depth, mip, on, background, H, W, K):
    """render's frame with K x K samples per pixel: the samples (H x W, the K-times grid) box
    filtered in linear light (background where nothing was drawn), to sRGB float32, and the AOVs
    of each pixel's centre sample (render._centre_samples). The block sums run in their own
    order: the image is within float rounding of the numpy path's (one 8-bit level at most)."""
    h, w = H // K, W // K
    idx = np.full(H * W, -1, np.int64)  # the fragment of every sample
    for i in prange(on.size):
        idx[on[i]] = i
    image = np.empty((h * w, 3), np.float32)
    normal = np.zeros((h * w, 3), np.float32)
    dep = np.zeros(h * w, np.float32)
    lvl = np.zeros(h * w, np.float32)
    uvpick = np.empty(h * w, np.int64)
    inv = 1.0 / (K * K)
    c0 = K // 2
    for q in prange(h * w):
        r, c = q // w, q % w
        s0 = s1 = s2 = 0.0
        for a in range(K):
            base = (r * K + a) * W + c * K
            for b in range(K):
                i = idx[base + b]
                if i >= 0:
                    s0 += rgb[i, 0]
                    s1 += rgb[i, 1]
                    s2 += rgb[i, 2]
                else:
                    s0 += background[0]
                    s1 += background[1]
                    s2 += background[2]
        image[q, 0], image[q, 1], image[q, 2] = _srgb32(s0 * inv), _srgb32(s1 * inv), _srgb32(s2 * inv)
        centre = (r * K + c0) * W + c * K + c0
        uvpick[q] = centre
        i = idx[centre]
        if i >= 0:
            for ch in range(3):
                normal[q, ch] = np.float32(nrm[i, ch])
            dep[q] = np.float32(depth[i])
            lvl[q] = np.float32(mip[i])
    return image.reshape(h, w, 3), normal.reshape(h, w, 3), dep.reshape(h, w), lvl.reshape(h, w), uvpick


frame_k = njit(cache=True, nogil=True, parallel=True)(_frame_k) if njit is not None else None
