"""The rasterizer, as the classic pipeline does it: model-view-projection, clipping at the near
plane, viewport, per-triangle scanline spans (edge functions), a z-buffer, and
perspective-correct barycentrics (screen barycentrics divided by w, renormalized).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bakery.bake.texels import TriangleScanner
from bakery.preview import jit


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


@dataclasses.dataclass(frozen=True)
class Screen:
    """Triangles on the screen, ready to scan: clipped at the near plane, in pixels.

    pix : (T, 3, 2) pixel coordinates (x right, y down); usable : (T,) finite and not culled;
    z, w : (T, 3) NDC depth and clip w of each corner; parent : (T,) mesh triangle;
    pbary : (T - n_whole, 3, 3) each corner's barycentrics in its parent, for the triangles
    after the first n_whole (those are whole mesh triangles: their pbary is the identity).
    """

    pix: np.ndarray
    usable: np.ndarray
    z: np.ndarray
    w: np.ndarray
    parent: np.ndarray
    pbary: np.ndarray
    n_whole: int = 0

    def all_pbary(self) -> np.ndarray:
        """(T, 3, 3) pbary of every triangle."""
        if not self.n_whole:
            return self.pbary
        return np.concatenate([np.broadcast_to(np.eye(3), (self.n_whole, 3, 3)), self.pbary])


def to_screen(vertices: np.ndarray, faces: np.ndarray, mvp: np.ndarray, width: int, height: int, *,
              cull_backfaces: bool = False) -> Screen:
    """Model-view-projection, near-plane clipping, viewport (and back-face culling when asked)."""
    H, W = int(height), int(width)
    v = np.asarray(vertices, dtype=np.float64)
    clip = np.concatenate([v, np.ones((len(v), 1))], axis=1) @ np.asarray(mvp, dtype=np.float64).T
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    if jit.enabled():  # the triangles wholly in front compiled, the few the near plane cuts as below
        pix, usable, z, w, parent, rest = jit.screen_inside(clip, faces, W, H, cull_backfaces, 1e-9)
        n_whole, pbary = len(parent), np.zeros((0, 3, 3))
        if len(rest):
            cut = _screen_numpy(clip, faces[rest], W, H, cull_backfaces)
            pix, usable = np.concatenate([pix, cut.pix]), np.concatenate([usable, cut.usable])
            z, w = np.concatenate([z, cut.z]), np.concatenate([w, cut.w])
            parent = np.concatenate([parent, rest[cut.parent]])
            pbary = cut.pbary
        return Screen(pix=pix, usable=usable, z=z, w=w, parent=parent, pbary=np.ascontiguousarray(pbary),
                      n_whole=n_whole)
    return _screen_numpy(clip, faces, W, H, cull_backfaces)


def _screen_numpy(clip: np.ndarray, faces: np.ndarray, W: int, H: int, cull_backfaces: bool) -> Screen:
    cc, parent, pbary = clip_near(clip, faces)
    w = cc[..., 3]
    ndc = cc[..., :3] / w[..., None]
    # viewport: NDC x right, y up -> pixels x right, y down
    pix = np.stack([(ndc[..., 0] + 1) * 0.5 * W, (1 - ndc[..., 1]) * 0.5 * H], axis=-1)
    usable = np.isfinite(pix).all(axis=(1, 2))
    if cull_backfaces:
        x, y = pix[..., 0], pix[..., 1]
        area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
        usable &= area < 0  # counter-clockwise in NDC is clockwise with y down
    return Screen(pix=np.ascontiguousarray(np.nan_to_num(pix)), usable=usable, z=np.ascontiguousarray(ndc[..., 2]),
                  w=np.ascontiguousarray(w), parent=np.ascontiguousarray(parent, dtype=np.int64),
                  pbary=np.ascontiguousarray(pbary))


def rasterize(vertices: np.ndarray, faces: np.ndarray, mvp: np.ndarray, width: int, height: int, *,
              cull_backfaces: bool = False, budget: int = 1 << 20) -> Fragments:
    """Draw triangles into a z-buffer.

    vertices : (V, 3) world positions; faces : (F, 3); mvp : (4, 4) world -> clip.
    Front faces are counter-clockwise seen from the camera; with cull_backfaces the others
    are skipped.
    """
    H, W = int(height), int(width)
    s = to_screen(vertices, faces, mvp, W, H, cull_backfaces=cull_backfaces)
    pix, usable, z, w, parent = s.pix, s.usable, s.z, s.w, s.parent
    pbary = s.all_pbary()
    scanner = TriangleScanner(pix, H, W, usable)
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
