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
    u, v : (n,) float32 Embree's barycentrics of the hit: point = (1-u-v) p0 + u p1 + v p2
    rays : number of rays cast
    """

    hit: np.ndarray
    distance: np.ndarray
    face: np.ndarray
    u: np.ndarray
    v: np.ndarray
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

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, *, threads: int | None = None,
                 pool: ThreadPoolExecutor | None = None):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self.vertices = np.asarray(vertices, dtype=np.float64)
        self.faces = np.asarray(faces, dtype=np.int64)
        lo = self.vertices.min(axis=0)
        hi = self.vertices.max(axis=0)
        self.center = (lo + hi) / 2.0
        half = float(np.linalg.norm(hi - lo)) / 2.0
        self.scale = half if half > 0 else 1.0
        self._scene = rtcore_scene.EmbreeScene()
        # Embree reads float3 vertices, and may load 16 bytes at the last one: one float of padding
        local = np.zeros(3 * len(self.vertices) + 1, np.float32)
        np.multiply(self.vertices - self.center, 1.0 / self.scale, out=local[:-1].reshape(-1, 3), casting="same_kind")
        index = self.faces.astype(np.uint32)
        self.shared = _attach_shared(self._scene, local, index)
        self._buffers = (local, index)  # Embree reads them in place for the scene's life
        self._native = None
        if not self.shared:
            TriangleMesh(self._scene, local[:-1].reshape(-1, 3), index.astype(np.int32))
        # commit (BVH build) now, not inside the first threaded call
        self._scene.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32), dists=np.zeros(1, np.float32))
        self.threads = threads or os.cpu_count() or 1
        self._own_pool = pool is None
        self._pool = pool if pool is not None else ThreadPoolExecutor(self.threads) if self.threads > 1 else None

    def __del__(self):
        self._scene = None  # the scene goes before the buffers it reads
        if getattr(self, "_native", None) is not None:
            self._native.release()
            self._native = None
        self._buffers = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def native(self) -> "NativeScene":
        """This scene for compiled code that casts its own rays one at a time (the light-map
        tracer): its RTCScene handle and Embree's rtcIntersect1 and rtcOccluded1. The handle is
        embreex's own scene where its layout is the known one, else a scene built here on the
        same buffers (the same triangles, the same hits)."""
        if self._native is None:
            self._native = NativeScene.of(self)
        return self._native

    def raw(self, origins32: np.ndarray, dirs32: np.ndarray, tfar32: np.ndarray, *, output: bool = True,
            parallel: bool = True):
        """Cast rays already in the scene's local float32 frame; threaded over chunks.

        This is the bare embreex call; benchmarks compare the baker's ray stage against it.
        Returns (primID (n,) int32, tfar (n,) float32, u (n,) float32, v (n,) float32,
        Ng (n, 3) float32 geometric normal, (v1 - v0) x (v2 - v0) unnormalized) when output is
        True, else (primID,) only.
        """
        # embreex writes the hit distance into the array it is given: pass a copy
        return self._cast(origins32, dirs32, np.array(tfar32, np.float32), output=output, parallel=parallel)

    def _cast(self, o32, d32, tfar32, *, output=True, parallel=True):
        """:meth:`raw` on a tfar array the call may overwrite."""
        n = len(o32)
        if not parallel or self._pool is None or n <= _CHUNK:
            r = self._scene.run(o32, d32, dists=tfar32, output=1 if output else 0)
            return (r["primID"], r["tfar"], r["u"], r["v"], r["Ng"]) if output else (r,)
        prim = np.empty(n, np.int32)
        tfar = np.empty(n, np.float32) if output else None
        u = np.empty(n, np.float32) if output else None
        v = np.empty(n, np.float32) if output else None
        ng = np.empty((n, 3), np.float32) if output else None

        def run(lo: int) -> None:
            hi = min(n, lo + _CHUNK)
            r = self._scene.run(o32[lo:hi], d32[lo:hi], dists=tfar32[lo:hi], output=1 if output else 0)
            if output:
                prim[lo:hi] = r["primID"]
                tfar[lo:hi] = r["tfar"]
                u[lo:hi] = r["u"]
                v[lo:hi] = r["v"]
                ng[lo:hi] = r["Ng"]
            else:
                prim[lo:hi] = r

        list(self._pool.map(run, range(0, n, _CHUNK)))
        return (prim, tfar, u, v, ng) if output else (prim,)

    def occluded_local(self, o32: np.ndarray, d32: np.ndarray, tfar32: np.ndarray, *, parallel: bool = True
                       ) -> np.ndarray:
        """Any-hit (occlusion) queries of rays already in the scene's local float32 frame:
        (n,) bool, True where something lies within tfar. Threaded over chunks like :meth:`raw`."""
        n = len(o32)
        out = np.empty(n, bool)

        def run(lo: int) -> None:
            hi = min(n, lo + _CHUNK)
            geom = self._scene.run(o32[lo:hi], d32[lo:hi], dists=tfar32[lo:hi], query="OCCLUDED")
            out[lo:hi] = geom != -1  # the geometry id of a blocker, -1 where the ray is free

        if parallel and self._pool is not None and n > _CHUNK:
            list(self._pool.map(run, range(0, n, _CHUNK)))
        else:
            for lo in range(0, n, _CHUNK):
                run(lo)
        return out

    def to_local(self, points: np.ndarray) -> np.ndarray:
        """(n, 3) float32 positions of mesh-unit points (n, 3) in the scene's recentred, scaled frame."""
        return ((np.asarray(points, np.float64) - self.center) * (1.0 / self.scale)).astype(np.float32)

    def closest_hits(self, origins: np.ndarray, dirs: np.ndarray, front: float, rear: float, *,
                     parallel: bool = True, components_first: bool = False) -> Hits:
        """From each origin, search along +dir up to `front` and along -dir up to `rear`,
        and keep the hit closest to the origin.

        origins : (n, 3) float64, dirs : (n, 3) float64 unit vectors; front, rear : mesh units,
        one for all rays or (n,) one per ray. With components_first, origins and dirs are (3, n).
        parallel : spread the rays over the thread pool (off when the caller is itself one of
        several threads).
        """
        if not components_first:
            origins, dirs = np.asarray(origins).T, np.asarray(dirs).T
        n = origins.shape[1]
        # into the scene's frame: recentred and scaled, then float32
        o32 = np.empty((n, 3), np.float32)
        d32 = np.empty((n, 3), np.float32)
        inv = 1.0 / self.scale
        for c in range(3):
            np.multiply(origins[c] - self.center[c], inv, out=o32[:, c], casting="same_kind")
            d32[:, c] = dirs[c]
        # a zero-length search still reports a surface exactly at the origin
        front_l = np.maximum(np.asarray(front, np.float64) / self.scale, 1e-7)
        rear_l = np.maximum(np.asarray(rear, np.float64) / self.scale, 1e-7)
        # outward first; the inward ray then only needs to look closer than a facing outward hit
        prim_o, t_o, u_o, v_o, face_o, extra_o = self._first_facing(
            o32, d32, d32, np.broadcast_to(front_l, (n,)).astype(np.float32), parallel)
        reach = np.broadcast_to(rear_l, (n,)).astype(np.float32)
        np.minimum(reach, t_o, out=reach, where=face_o)
        prim_i, t_i, u_i, v_i, face_i, extra_i = self._first_facing(o32, np.negative(d32), d32, reach, parallel)
        hit_o, hit_i = prim_o >= 0, prim_i >= 0
        # the closest hit on a surface facing the low; failing that, the closest hit at all
        closer = np.where(hit_i, t_o <= t_i, True) & hit_o
        use_out = np.where(face_o == face_i, closer, face_o)
        hit = hit_o | hit_i
        face = np.where(use_out, prim_o, prim_i).astype(np.int64)
        face[~hit] = -1
        dist = np.where(use_out, t_o, -t_i).astype(np.float64)
        dist *= self.scale
        dist[~hit] = 0.0
        return Hits(hit=hit, distance=dist, face=face, u=np.where(use_out, u_o, u_i), v=np.where(use_out, v_o, v_i),
                    rays=2 * n + extra_o + extra_i)

    def _first_facing(self, o32, d32, ref_dirs, tmax, parallel):
        """Cast, and where the first hit is on a surface facing away from `ref_dirs` (the low
        normal), cast once more from just past it, so that a thin shell's back does not hide
        the surface behind it. `tmax` is overwritten.

        Returns (prim (n,) int32, t (n,) float32 from the origin, u, v (n,) float32,
        facing (n,) bool, extra rays cast).
        """
        tmax_in = tmax.copy()
        prim, t, u, v, ng = self._cast(o32, d32, tmax, parallel=parallel)
        facing = self._facing(prim, ng, ref_dirs)
        back = np.flatnonzero((prim >= 0) & ~facing)
        if back.size:
            # the arrays may be embreex's own: take copies before writing into them
            prim, t, u, v = prim.copy(), t.copy(), u.copy(), v.copy()
            # restart a hair beyond the back-facing hit, with what is left of the search
            step = t[back] * np.float32(1.0 + 1e-5) + np.float32(1e-6)
            o2 = o32[back] + step[:, None] * d32[back]
            left = np.maximum(tmax_in[back] - step, np.float32(0.0)).astype(np.float32)
            p2, t2, u2, v2, ng2 = self._cast(np.ascontiguousarray(o2), np.ascontiguousarray(d32[back]), left,
                                             parallel=parallel)
            take = self._facing(p2, ng2, ref_dirs[back])  # a facing surface behind the back face wins
            idx = back[take]
            prim[idx] = p2[take]
            t[idx] = t2[take] + step[take]
            u[idx], v[idx] = u2[take], v2[take]
            facing[idx] = True
        return prim, t, u, v, facing, int(back.size)

    @staticmethod
    def _facing(prim, ng, ref_dirs):
        """Hits whose triangle (by Embree's geometric normal) faces the reference direction's side."""
        ref = ref_dirs.astype(np.float32, copy=False)
        dot = ng[:, 0] * ref[:, 0]  # column by column: twice as fast as einsum on (n, 3) float32
        dot += ng[:, 1] * ref[:, 1]
        dot += ng[:, 2] * ref[:, 2]
        return (prim >= 0) & (dot > 0)


class SceneSet:
    """The high's Embree scenes for a bake: one over the whole high, or one per group of high
    triangles (the high parts matched to a low part: see parts.py), so that a low part's rays
    see only its own high parts. Groups of the same triangles share one scene; every scene is
    built from its own triangles' vertices only (recentred and scaled on its own box, as if
    that group were baked alone).

    vertices : (V, 3) float64; faces : (F, 3) int
    groups : list of (k,) int arrays of high triangles, one per group; None: one group, the whole high
    threads : worker threads shared by all scenes (None: one per core)
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, groups: list | None = None, *,
                 threads: int | None = None):
        faces = np.asarray(faces, dtype=np.int64)
        self.threads = threads or os.cpu_count() or 1
        if groups is None:
            self.scenes = [RayCaster(vertices, faces, threads=self.threads)]
            self.face_maps = [None]
            self.scene_of_group = np.zeros(1, np.int64)
            self._pool = None
            return
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        self.scenes, self.face_maps, index, of_group = [], [], {}, []
        for g in groups:
            tris = np.unique(np.asarray(g, dtype=np.int64))
            key = tris.tobytes()
            if key not in index:
                sub = faces[tris]
                used = np.unique(sub)
                remap = np.zeros(len(vertices), np.int64)
                remap[used] = np.arange(len(used))
                index[key] = len(self.scenes)
                self.scenes.append(RayCaster(vertices[used], remap[sub], threads=self.threads, pool=self._pool))
                self.face_maps.append(tris)
            of_group.append(index[key])
        self.scene_of_group = np.asarray(of_group, np.int64)

    def close(self) -> None:
        for s in self.scenes:
            s.close()
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def closest_hits(self, origins: np.ndarray, dirs: np.ndarray, front, rear, *, group: np.ndarray | None = None,
                     parallel: bool = True, components_first: bool = False) -> Hits:
        """:meth:`RayCaster.closest_hits` with each ray against its group's scene.

        group : (n,) int group of each ray (None: group 0). front, rear : scalars or (n,).
        Hit faces are the high's own triangle indices.
        """
        if len(self.scenes) == 1:
            hits = self.scenes[0].closest_hits(origins, dirs, front, rear, parallel=parallel,
                                               components_first=components_first)
            return hits if self.face_maps[0] is None else _map_faces(hits, self.face_maps[0])
        scene = self.scene_of_group[np.zeros(len(origins[0] if components_first else origins), np.int64)
                                    if group is None else group]
        n = len(scene)
        out = dict(hit=np.zeros(n, bool), distance=np.zeros(n), face=np.full(n, -1, np.int64),
                   u=np.zeros(n, np.float32), v=np.zeros(n, np.float32))
        rays = 0
        order = np.argsort(scene, kind="stable")
        cuts = np.flatnonzero(np.diff(scene[order])) + 1
        for idx in np.split(order, cuts):
            s = int(scene[idx[0]])
            o = origins[:, idx] if components_first else origins[idx]
            d = dirs[:, idx] if components_first else dirs[idx]
            f = front[idx] if np.ndim(front) else front
            r = rear[idx] if np.ndim(rear) else rear
            h = _map_faces(self.scenes[s].closest_hits(o, d, f, r, parallel=parallel, components_first=components_first),
                           self.face_maps[s])
            for key in out:
                out[key][idx] = getattr(h, key)
            rays += h.rays
        return Hits(rays=rays, **out)


@dataclasses.dataclass
class NativeScene:
    """An RTCScene and the entry points compiled code calls on it: intersect1(scene, rayhit,
    args) and occluded1(scene, ray, args), every argument a 64-bit address (args 0: Embree's
    defaults). The ray and hit are Embree's RTCRayHit, 16-byte aligned: org, tnear, dir, time,
    tfar, mask, id, flags, then Ng, u, v, primID, geomID, instID (32-bit words 0-19). The same
    for K = `lanes` rays at once where the device traces K-ray packets natively (16 with
    AVX-512, else 8 with AVX), intersectk(valid, scene, rayhitK, args) and occludedk(valid,
    scene, rayK, args) (rtcIntersect16 / rtcOccluded16 or rtcIntersect8 / rtcOccluded8): valid
    K int32 (-1 a ray to trace, 0 none), RTCRayHitK each of those fields as K words in a row
    (org_x at 0, tfar at 8K, u at 15K, v at 16K, primID at 17K, geomID at 18K), both aligned to
    4K bytes. lanes 0: no packets (intersectk, occludedk then rtcIntersect8 and rtcOccluded8,
    not called)."""

    scene: int
    intersect1: object
    occluded1: object
    intersectk: object
    occludedk: object
    lanes: int = 0  # the packets' width the device traces natively (16, 8), 0 for none
    owned: tuple | None = None  # (device, scene) this object releases

    @classmethod
    def of(cls, caster: "RayCaster") -> "NativeScene":
        import ctypes

        lib = _embree()
        if lib is None:
            raise RuntimeError("the Embree library embreex loaded was not found for the light-map tracer")
        u64 = ctypes.c_uint64
        proto = ctypes.CFUNCTYPE(None, u64, u64, u64)
        protok = ctypes.CFUNCTYPE(None, u64, u64, u64, u64)

        def made(scene, owned=None):
            lanes = _lanes(lib, scene)
            names = ("rtcIntersect16", "rtcOccluded16") if lanes == 16 else ("rtcIntersect8", "rtcOccluded8")
            single = ("rtcIntersect1", "rtcOccluded1")
            entry = [proto(ctypes.cast(getattr(lib, n), ctypes.c_void_p).value) for n in single]
            entry += [protok(ctypes.cast(getattr(lib, n), ctypes.c_void_p).value) for n in names]
            return cls(scene, *entry, lanes=lanes, owned=owned)

        handles = _handles(caster._scene) if caster.shared else None
        if handles is not None and handles[0]:
            return made(handles[0])
        vp = ctypes.c_void_p
        for name, res, args in (("rtcNewDevice", vp, [ctypes.c_char_p]), ("rtcNewScene", vp, [vp]),
                                ("rtcCommitScene", None, [vp]), ("rtcReleaseScene", None, [vp])):
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = res, args
        device = lib.rtcNewDevice(None)
        scene = lib.rtcNewScene(device)
        if not device or not scene:
            raise RuntimeError("Embree could not make a scene for the light-map tracer")
        if not _attach_triangles(lib, device, scene, *caster._buffers):
            raise RuntimeError("Embree could not make a scene for the light-map tracer")
        lib.rtcCommitScene(scene)
        return made(scene, (device, scene))

    def release(self) -> None:
        if self.owned is not None:
            lib = _embree()
            lib.rtcReleaseScene(self.owned[1])
            lib.rtcReleaseDevice(self.owned[0])
            self.owned = None


def _lanes(lib, scene: int) -> int:
    """The widest ray packets the device of an RTCScene traces natively: 16 (Embree built with
    AVX-512, on a processor with it), 8 (AVX), else 0."""
    import ctypes

    prop = lib.rtcGetDeviceProperty
    prop.restype, prop.argtypes = ctypes.c_ssize_t, [ctypes.c_void_p, ctypes.c_int]
    device = lib.rtcGetSceneDevice(scene)  # a new reference
    try:  # RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED, RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED
        return 16 if prop(device, 34) else 8 if prop(device, 33) else 0
    finally:
        lib.rtcReleaseDevice(device)


def _map_faces(hits: Hits, face_map: np.ndarray) -> Hits:
    """Hits of a scene of some of the high's triangles, with the high's own triangle indices."""
    face = np.where(hits.hit, face_map[np.maximum(hits.face, 0)], -1)
    return dataclasses.replace(hits, face=face)


# -- building the scene without embreex's per-element copy ----------------------------------
#
# embreex's TriangleMesh copies every coordinate and index into Embree with Python-level
# indexing: 0.26 s for a 500k-triangle mesh, a fifth of a 1024^2 bake. Embree itself can read
# the numpy buffers in place (rtcSetSharedGeometryBuffer): that needs the scene and device
# handles, which embreex keeps in its extension types' C structs. They are read here only after
# the layout is proven on the live objects (a public field's value at its expected offset, the
# device object's address at its offset, and Embree's own rtcGetSceneDevice agreeing); on any
# doubt, the caller uses TriangleMesh. Results are identical either way (tested).

_RTC_GEOMETRY_TYPE_TRIANGLE = 0
_RTC_BUFFER_TYPE_INDEX, _RTC_BUFFER_TYPE_VERTEX = 0, 1
_RTC_FORMAT_UINT3, _RTC_FORMAT_FLOAT3 = 0x5003, 0x9003
_embree_lib = None


def _embree():
    """ctypes handle of the libembree4 that embreex loaded, or None."""
    global _embree_lib
    if _embree_lib is None:
        import ctypes
        import glob

        import embreex

        _embree_lib = False
        root = os.path.dirname(os.path.abspath(embreex.__file__))
        # where wheels put it: auditwheel (Linux), delocate (macOS), delvewheel (Windows)
        candidates = [p for pattern in ("../embreex.libs/*embree4*", ".dylibs/*embree4*", "*embree4*.so*",
                                        "*embree4*.dll", "../embreex.libs/*embree4*.dll")
                      for p in sorted(glob.glob(os.path.join(root, pattern)))]
        try:
            with open("/proc/self/maps") as fh:  # the copy already mapped into this process, first
                candidates = sorted({ln.split()[-1] for ln in fh if "libembree4" in ln}) + candidates
        except OSError:
            pass
        for path in _then_system(candidates):
            try:
                lib = ctypes.CDLL(path)
                fns = (lib.rtcNewGeometry, lib.rtcSetSharedGeometryBuffer, lib.rtcCommitGeometry,
                       lib.rtcAttachGeometry, lib.rtcReleaseGeometry, lib.rtcGetSceneDevice, lib.rtcReleaseDevice)
            except (OSError, AttributeError):
                continue
            vp, sz = ctypes.c_void_p, ctypes.c_size_t
            fns[0].restype, fns[0].argtypes = vp, [vp, ctypes.c_int]
            fns[1].restype, fns[1].argtypes = None, [vp, ctypes.c_int, ctypes.c_uint, ctypes.c_int, vp, sz, sz, sz]
            fns[2].restype, fns[2].argtypes = None, [vp]
            fns[3].restype, fns[3].argtypes = ctypes.c_uint, [vp, vp]
            fns[4].restype, fns[4].argtypes = None, [vp]
            fns[5].restype, fns[5].argtypes = vp, [vp]
            fns[6].restype, fns[6].argtypes = None, [vp]
            _embree_lib = lib
            break
    return _embree_lib or None


def _then_system(candidates):
    """The candidates, then the system's libembree4 (asked for only when none of them loads:
    find_library may run ldconfig or a compiler)."""
    import ctypes.util

    yield from candidates
    found = ctypes.util.find_library("embree4")
    if found:
        yield found


def _handles(scene) -> tuple[int, int] | None:
    """(RTCScene, RTCDevice) of an embreex EmbreeScene, when its C layout is the known one:
    PyObject header, RTCScene scene_i, int is_committed, EmbreeDevice device (whose struct is a
    header and RTCDevice device)."""
    import ctypes
    import gc

    from embreex import rtcore

    if type(scene).__basicsize__ != 40 or rtcore.EmbreeDevice.__basicsize__ != 24:
        return None
    referents = gc.get_referents(scene)
    if len(referents) != 1 or type(referents[0]) is not rtcore.EmbreeDevice:
        return None
    device_obj = referents[0]
    base = id(scene)
    before = scene.is_committed
    try:
        scene.is_committed = 0x5A5A5A
        if ctypes.c_int.from_address(base + 24).value != 0x5A5A5A:
            return None
    finally:
        scene.is_committed = before
    if ctypes.c_void_p.from_address(base + 32).value != id(device_obj):
        return None
    return ctypes.c_void_p.from_address(base + 16).value, ctypes.c_void_p.from_address(id(device_obj) + 16).value


def _attach_shared(scene, vertices: np.ndarray, index: np.ndarray) -> bool:
    """Attach a triangle geometry reading `vertices` ((3V + 1,) float32) and `index` ((F, 3)
    uint32) in place; False (nothing attached) when this embreex is not the known one."""
    lib = _embree()
    handles = _handles(scene) if lib is not None else None
    if handles is None or not all(handles) or scene.is_committed:
        return False
    scene_h, device_h = handles
    owner = lib.rtcGetSceneDevice(scene_h)
    lib.rtcReleaseDevice(owner)
    if owner != device_h:
        return False
    return _attach_triangles(lib, device_h, scene_h, vertices, index)


def _attach_triangles(lib, device, scene, vertices: np.ndarray, index: np.ndarray) -> bool:
    """Attach to an uncommitted RTCScene a triangle geometry that reads `vertices` ((3V + 1,)
    float32) and `index` ((F, 3) uint32) in place; False when Embree makes no geometry."""
    geom = lib.rtcNewGeometry(device, _RTC_GEOMETRY_TYPE_TRIANGLE)
    if not geom:
        return False
    lib.rtcSetSharedGeometryBuffer(geom, _RTC_BUFFER_TYPE_VERTEX, 0, _RTC_FORMAT_FLOAT3, vertices.ctypes.data, 0, 12,
                                   (len(vertices) - 1) // 3)
    lib.rtcSetSharedGeometryBuffer(geom, _RTC_BUFFER_TYPE_INDEX, 0, _RTC_FORMAT_UINT3, index.ctypes.data, 0, 12,
                                   len(index))
    lib.rtcCommitGeometry(geom)
    lib.rtcAttachGeometry(scene, geom)
    lib.rtcReleaseGeometry(geom)
    return True

