"""Ray casting against the high mesh with Embree (embreex), the one adapter to it.

Geometry is recentred on its bounding-box centre and scaled to unit half-diagonal before it
goes to float32, so that far-from-origin or huge / tiny meshes keep their precision: a hit is
then exact to about 1e-7 of the high mesh's size, whatever its scale or position.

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

    def raw(self, origins32: np.ndarray, dirs32: np.ndarray, tfar32: np.ndarray, *, output: bool = True,
            parallel: bool = True):
        """Cast rays already in the scene's local float32 frame; threaded over chunks.

        This is the bare embreex call; benchmarks compare the baker's ray stage against it.
        Returns (primID (n,) int32, tfar (n,) float32, u (n,) float32, v (n,) float32,
        Ng (n, 3) float32 geometric normal, (v1 - v0) x (v2 - v0) unnormalized) when output is
        True, else (primID,) only.
        """
        n = len(origins32)
        prim = np.empty(n, np.int32)
        tfar = np.empty(n, np.float32) if output else None
        u = np.empty(n, np.float32) if output else None
        v = np.empty(n, np.float32) if output else None
        ng = np.empty((n, 3), np.float32) if output else None

        def run(lo: int) -> None:
            hi = min(n, lo + _CHUNK)
            # embreex writes the hit distance into the array it is given: pass a copy
            r = self._scene.run(origins32[lo:hi], dirs32[lo:hi], dists=tfar32[lo:hi].copy(), output=1 if output else 0)
            if output:
                prim[lo:hi] = r["primID"]
                tfar[lo:hi] = r["tfar"]
                u[lo:hi] = r["u"]
                v[lo:hi] = r["v"]
                ng[lo:hi] = r["Ng"]
            else:
                prim[lo:hi] = r

        starts = range(0, n, _CHUNK)
        if not parallel or self._pool is None or n <= _CHUNK:
            for s in starts:
                run(s)
        else:
            list(self._pool.map(run, starts))
        return (prim, tfar, u, v, ng) if output else (prim,)

    def closest_hits(self, origins: np.ndarray, dirs: np.ndarray, front: float, rear: float, *,
                     parallel: bool = True) -> Hits:
        """From each origin, search along +dir up to `front` and along -dir up to `rear`,
        and keep the hit closest to the origin.

        origins : (n, 3) float64, dirs : (n, 3) float64 unit vectors; distances in mesh units.
        parallel : spread the rays over the thread pool (off when the caller is itself one of
        several threads).
        """
        n = len(origins)
        # into the scene's frame: recentred and scaled, then float32
        o32 = np.empty((n, 3), np.float32)
        np.multiply(np.subtract(origins, self.center), 1.0 / self.scale, out=o32, casting="same_kind")
        d32 = np.asarray(dirs, dtype=np.float32)
        # a zero-length search still reports a surface exactly at the origin
        front_l, rear_l = max(front / self.scale, 1e-7), max(rear / self.scale, 1e-7)
        # outward first; the inward ray then only needs to look closer than a facing outward hit
        out = self._first_facing(o32, d32, d32, np.full(n, front_l, np.float32), parallel)
        reach = np.where(out[3], np.minimum(out[1], np.float32(rear_l)), np.float32(rear_l)).astype(np.float32)
        inn = self._first_facing(o32, np.negative(d32), d32, reach, parallel)
        rays = 2 * n + out[5] + inn[5]
        prim_o, t_o, uv_o, face_o = out[0], np.where(out[0] >= 0, out[1], np.inf), out[2], out[3]
        prim_i, t_i, uv_i, face_i = inn[0], np.where(inn[0] >= 0, inn[1], np.inf), inn[2], inn[3]
        # the closest hit on a surface facing the low; failing that, the closest hit at all
        use_out = np.where(face_o == face_i, t_o <= t_i, face_o)
        hit = (prim_o >= 0) | (prim_i >= 0)
        face = np.where(use_out, prim_o, prim_i).astype(np.int64)
        face[~hit] = -1
        buv = np.where(use_out[:, None], uv_o, uv_i).astype(np.float64)
        bary = np.stack([1.0 - buv[:, 0] - buv[:, 1], buv[:, 0], buv[:, 1]], axis=1)
        dist = np.where(use_out, t_o, -t_i).astype(np.float64) * self.scale
        dist[~hit] = 0.0
        return Hits(hit=hit, distance=dist, face=face, bary=bary, rays=rays)

    def _first_facing(self, o32, d32, ref_dirs, tmax, parallel):
        """Cast, and where the first hit is on a surface facing away from `ref_dirs` (the low
        normal), cast once more from just past it, so that a thin shell's back does not hide
        the surface behind it.

        Returns (prim (n,) int32, t (n,) float32 from the origin, uv (n, 2) float32,
        facing (n,) bool, -, extra rays cast).
        """
        prim, t, u, v, ng = self.raw(o32, d32, tmax, parallel=parallel)
        uv = np.stack([u, v], axis=1)
        facing = self._facing(prim, ng, ref_dirs)
        back = np.flatnonzero((prim >= 0) & ~facing)
        extra = 0
        if back.size:
            # restart a hair beyond the back-facing hit, with what is left of the search
            step = t[back] * np.float32(1.0 + 1e-5) + np.float32(1e-6)
            o2 = o32[back] + step[:, None] * d32[back]
            left = np.maximum(tmax[back] - step, np.float32(0.0)).astype(np.float32)
            p2, t2, u2, v2, ng2 = self.raw(np.ascontiguousarray(o2), np.ascontiguousarray(d32[back]), left,
                                           parallel=parallel)
            extra = int(back.size)
            f2 = self._facing(p2, ng2, ref_dirs[back])
            take = f2  # a facing surface behind the back face wins
            idx = back[take]
            prim[idx] = p2[take]
            t[idx] = t2[take] + step[take]
            uv[idx, 0], uv[idx, 1] = u2[take], v2[take]
            facing[idx] = True
        return prim, t, uv, facing, None, extra

    @staticmethod
    def _facing(prim, ng, ref_dirs):
        """Hits whose triangle (by Embree's geometric normal) faces the reference direction's side."""
        return (prim >= 0) & (np.einsum("ij,ij->i", ng, ref_dirs.astype(np.float32, copy=False)) > 0)
