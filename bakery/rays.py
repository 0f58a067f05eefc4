"""Ray casting against the high mesh with Embree (embreex), the one adapter to it.

Geometry is recentred on its bounding-box centre and scaled to unit half-diagonal before it
goes to float32, so that far-from-origin or huge / tiny meshes keep their precision. Hits are
then refined in float64: the ray is intersected again with the plane of the triangle Embree
found, and barycentrics are recomputed from the original float64 vertices.

Embree releases the GIL, so rays are cast in chunks on a thread pool (one thread per core).
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

_CHUNK = 1 << 16  # rays per embree call when threading


@dataclasses.dataclass(frozen=True)
class Hits:
    """Closest hits of a batch of sample points.

    hit : (n,) bool, a hit within front/rear
    distance : (n,) float64 signed distance along the direction (positive outward), 0 on a miss
    face : (n,) int64 high triangle, -1 on a miss
    bary : (n, 3) float64 barycentrics of the hit in that triangle
    rays : number of rays cast
    """

    hit: np.ndarray
    distance: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    rays: int


class RayCaster:
    """Embree scene of one triangle mesh.

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int
    threads : int, optional
        Worker threads (default: all cores).
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, *, threads: int | None = None):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self.vertices = np.asarray(vertices, dtype=np.float64)
        self.faces = np.asarray(faces, dtype=np.int64)
        lo = self.vertices.min(axis=0)
        hi = self.vertices.max(axis=0)
        self.center = (lo + hi) / 2.0
        half = float(np.linalg.norm(hi - lo)) / 2.0
        self.scale = half if half > 0 else 1.0
        local = ((self.vertices - self.center) / self.scale).astype(np.float32)
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(self._scene, local, self.faces.astype(np.int32))
        # commit (BVH build) now, not inside the first threaded call
        self._scene.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32), dists=np.zeros(1, np.float32))
        self.threads = threads or os.cpu_count() or 1
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def raw(self, origins32: np.ndarray, dirs32: np.ndarray, tfar32: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cast rays already in the scene's local float32 frame: (primID (n,) int32, tfar (n,) float32).

        This is the bare embreex call, threaded over chunks; benchmarks compare against it.
        """
        n = len(origins32)
        prim = np.empty(n, np.int32)
        tfar = np.empty(n, np.float32)

        def run(lo: int) -> None:
            hi = min(n, lo + _CHUNK)
            r = self._scene.run(origins32[lo:hi], dirs32[lo:hi], dists=tfar32[lo:hi].copy(), output=1)
            prim[lo:hi] = r["primID"]
            tfar[lo:hi] = r["tfar"]

        starts = range(0, n, _CHUNK)
        if self._pool is None or n <= _CHUNK:
            for s in starts:
                run(s)
        else:
            list(self._pool.map(run, starts))
        return prim, tfar

    def closest_hits(self, origins: np.ndarray, dirs: np.ndarray, front: float, rear: float) -> Hits:
        """From each origin, search along +dir up to `front` and along -dir up to `rear`,
        and keep the hit closest to the origin.

        origins : (n, 3) float64, dirs : (n, 3) float64 unit vectors; distances in mesh units.
        """
        o = np.asarray(origins, dtype=np.float64)
        d = np.asarray(dirs, dtype=np.float64)
        n = len(o)
        o32 = ((o - self.center) / self.scale).astype(np.float32)
        d32 = d.astype(np.float32)
        o2 = np.concatenate([o32, o32])
        d2 = np.concatenate([d32, -d32])
        tmax = np.concatenate([np.full(n, front / self.scale, np.float32), np.full(n, rear / self.scale, np.float32)])
        # a zero-length search can still report a surface exactly at the origin
        tmax = np.maximum(tmax, np.float32(1e-7))
        prim, tfar = self.raw(o2, d2, tmax)
        out_hit, in_hit = prim[:n] >= 0, prim[n:] >= 0
        t_out = np.where(out_hit, tfar[:n], np.inf)
        t_in = np.where(in_hit, tfar[n:], np.inf)
        use_out = t_out <= t_in
        hit = out_hit | in_hit
        face = np.where(use_out, prim[:n], prim[n:]).astype(np.int64)
        face[~hit] = -1
        sgn = np.where(use_out, 1.0, -1.0)
        dist, bary = self._refine(o, d * sgn[:, None], face, np.where(use_out, t_out, t_in) * self.scale)
        return Hits(hit=hit, distance=np.where(hit, dist * sgn, 0.0), face=face, bary=bary, rays=2 * n)

    def _refine(self, o, d, face, t_guess):
        """Float64 distance and barycentrics of each ray's hit on its (known) triangle."""
        n = len(o)
        dist = np.zeros(n)
        bary = np.zeros((n, 3))
        bary[:, 0] = 1.0
        hit = face >= 0
        if not hit.any():
            return dist, bary
        tri = self.vertices[self.faces[face[hit]]]
        oh, dh = o[hit], d[hit]
        e1 = tri[:, 1] - tri[:, 0]
        e2 = tri[:, 2] - tri[:, 0]
        ng = np.cross(e1, e2)
        denom = np.einsum("ij,ij->i", dh, ng)
        num = np.einsum("ij,ij->i", tri[:, 0] - oh, ng)
        # grazing rays: keep embree's distance where the plane solve is ill-conditioned
        scale = np.linalg.norm(ng, axis=1)
        good = np.abs(denom) > 1e-12 * scale
        t = np.where(good, num / np.where(good, denom, 1.0), t_guess[hit])
        t = np.where(np.isfinite(t) & (t >= 0), t, t_guess[hit])
        p = oh + t[:, None] * dh
        # barycentrics by projection onto the triangle's plane (least squares in e1, e2)
        w = p - tri[:, 0]
        d11 = np.einsum("ij,ij->i", e1, e1)
        d12 = np.einsum("ij,ij->i", e1, e2)
        d22 = np.einsum("ij,ij->i", e2, e2)
        dw1 = np.einsum("ij,ij->i", w, e1)
        dw2 = np.einsum("ij,ij->i", w, e2)
        det = d11 * d22 - d12 * d12
        ok = det > 0
        sdet = np.where(ok, det, 1.0)
        b1 = np.where(ok, (d22 * dw1 - d12 * dw2) / sdet, 1.0 / 3.0)
        b2 = np.where(ok, (d11 * dw2 - d12 * dw1) / sdet, 1.0 / 3.0)
        b = np.stack([1.0 - b1 - b2, b1, b2], axis=1)
        b = np.clip(b, 0.0, 1.0)
        b /= b.sum(axis=1, keepdims=True)
        dist[hit] = t
        bary[hit] = b
        return dist, bary
