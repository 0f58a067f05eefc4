"""The rasterizer, as the classic pipeline does it: model-view-projection, clipping at the near
plane, viewport, per-triangle scanline spans (edge functions), a z-buffer, and
perspective-correct barycentrics (screen barycentrics divided by w, renormalized).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..texels import TriangleScanner
from . import jit


@dataclasses.dataclass(frozen=True)
class Fragments:
    """The visible surface at every pixel (row-major, row 0 at the top).

    face : (H*W,) int64 mesh triangle, -1 where nothing was drawn
    bary : (H*W, 3) float64 perspective-correct barycentrics in that triangle
    depth : (H*W,) float64 NDC depth (inf where empty)
    """

    height: int
    width: int
    face: np.ndarray
    bary: np.ndarray
    depth: np.ndarray

    @property
    def mask(self) -> np.ndarray:
        return self.face >= 0


def clip_near(clip: np.ndarray, faces: np.ndarray, eps: float = 1e-9):
    """Clip triangles against the near plane z + w >= 0 (and w > 0).

    clip : (V, 4) clip-space vertices; faces : (F, 3).
    Returns corner clip coordinates (T, 3, 4), parent face (T,), and each corner's barycentric
    weights in its parent triangle (T, 3, 3).
    """
    c = clip[faces]  # (F, 3, 4)
    d = c[..., 2] + c[..., 3]  # signed distance to the near plane
    inside = (d >= 0) & (c[..., 3] > eps)
    n_in = inside.sum(axis=1)
    eye3 = np.eye(3)
    out_c, out_p, out_b = [], [], []
    keep = n_in == 3
    out_c.append(c[keep])
    out_p.append(np.flatnonzero(keep))
    out_b.append(np.broadcast_to(eye3, (int(keep.sum()), 3, 3)))
    for count in (1, 2):
        sel = np.flatnonzero(n_in == count)
        if not sel.size:
            continue
        # rotate each triangle so its odd corner (the one inside, or the one outside) is first
        odd = inside[sel] if count == 1 else ~inside[sel]
        r = np.argmax(odd, axis=1)
        idx = (r[:, None] + np.arange(3)[None, :]) % 3
        cc = np.take_along_axis(c[sel], idx[:, :, None], axis=1)
        dd = np.take_along_axis(d[sel], idx, axis=1)
        bb = eye3[idx]  # corner weights after rotation (n, 3, 3)

        def cut(a, b):
            t = (dd[:, a] / (dd[:, a] - dd[:, b]))[:, None]
            return cc[:, a] + t * (cc[:, b] - cc[:, a]), bb[:, a] + t * (bb[:, b] - bb[:, a])

        p01, b01 = cut(0, 1)
        p02, b02 = cut(0, 2)
        if count == 1:  # corner 0 inside: (0, 0-1 cut, 0-2 cut)
            out_c.append(np.stack([cc[:, 0], p01, p02], axis=1))
            out_b.append(np.stack([bb[:, 0], b01, b02], axis=1))
            out_p.append(sel)
        else:  # corner 0 outside: the quad (0-1 cut, 1, 2, 0-2 cut) as two triangles
            out_c.append(np.stack([p01, cc[:, 1], cc[:, 2]], axis=1))
            out_b.append(np.stack([b01, bb[:, 1], bb[:, 2]], axis=1))
            out_p.append(sel)
            out_c.append(np.stack([p01, cc[:, 2], p02], axis=1))
            out_b.append(np.stack([b01, bb[:, 2], b02], axis=1))
            out_p.append(sel)
    return np.concatenate(out_c), np.concatenate(out_p), np.concatenate(out_b)


def rasterize(vertices: np.ndarray, faces: np.ndarray, mvp: np.ndarray, width: int, height: int, *,
              cull_backfaces: bool = False, budget: int = 1 << 20) -> Fragments:
    """Draw triangles into a z-buffer.

    vertices : (V, 3) world positions; faces : (F, 3); mvp : (4, 4) world -> clip.
    Front faces are counter-clockwise seen from the camera; with cull_backfaces the others
    are skipped.
    """
    H, W = int(height), int(width)
    v = np.asarray(vertices, dtype=np.float64)
    clip = np.concatenate([v, np.ones((len(v), 1))], axis=1) @ np.asarray(mvp, dtype=np.float64).T
    cc, parent, pbary = clip_near(clip, np.asarray(faces, dtype=np.int64))
    w = cc[..., 3]
    ndc = cc[..., :3] / w[..., None]
    # viewport: NDC x right, y up -> pixels x right, y down
    pix = np.stack([(ndc[..., 0] + 1) * 0.5 * W, (1 - ndc[..., 1]) * 0.5 * H], axis=-1)
    usable = np.isfinite(pix).all(axis=(1, 2))
    if cull_backfaces:
        x, y = pix[..., 0], pix[..., 1]
        area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
        usable &= area < 0  # counter-clockwise in NDC is clockwise with y down
    z = ndc[..., 2]
    if jit.enabled():
        face, bary, depth = jit.scan_zbuffer_all(np.ascontiguousarray(np.nan_to_num(pix)), usable,
                                                 np.ascontiguousarray(z), np.ascontiguousarray(w),
                                                 np.ascontiguousarray(pbary),
                                                 np.ascontiguousarray(parent, dtype=np.int64), H, W)
        return Fragments(H, W, face, bary, depth)
    scanner = TriangleScanner(np.nan_to_num(pix), H, W, usable)
    face = np.full(H * W, -1, np.int64)
    bary = np.zeros((H * W, 3))
    depth = np.full(H * W, np.inf)
    rows = max(1, budget // max(1, 4 * W))
    for s0 in range(0, H, rows):
        s1 = min(H, s0 + rows)
        px, tri, b = scanner.scan(s0, s1, budget)
        if not len(px):
            continue
        # depth is affine in screen space; the nearest fragment wins, ties to the lower triangle
        zf = np.einsum("nk,nk->n", b, z[tri])
        local = px - s0 * W
        zbuf = np.full((s1 - s0) * W, np.inf)
        np.minimum.at(zbuf, local, zf)
        front = zf <= zbuf[local]
        px, tri, b, zf, local = px[front], tri[front], b[front], zf[front], local[front]
        first = np.full((s1 - s0) * W, np.iinfo(np.int64).max)
        np.minimum.at(first, local, tri)
        win = tri == first[local]
        px, tri, b, zf = px[win], tri[win], b[win], zf[win]
        # perspective-correct: interpolate b / w, renormalize
        pb = b / w[tri]
        pb /= pb.sum(axis=1, keepdims=True)
        face[px] = parent[tri]
        bary[px] = np.einsum("nk,nkj->nj", pb, pbary[tri])
        depth[px] = zf
    return Fragments(H, W, face, bary, depth)
