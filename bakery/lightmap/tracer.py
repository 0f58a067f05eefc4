"""Irradiance at surface points by Monte Carlo path tracing on Embree: what a light map holds.

E(p) = integral over the hemisphere of L_in(p, w) cos(theta) dw, in the units of the lights
(a point light of intensity I: I cos / s^2; an emitter of radiance L: the integral of L cos over
the solid angle it covers). The paths are followed in compiled code that casts their rays
through Embree's own C entry points, in packets of 16 or 8 rays where the processor has them
(kernels.py), spread over the cores.

At each vertex x (the texel's point first):

- next-event estimation to every punctual light (point, spot, directional: a shadow ray each)
  and to one point of the emissive triangles (emitters.py: chosen by their importance from x,
  uniform over the chosen one's solid angle when it is near, over its area when not), that one
  weighted against the bounce's own chance of finding it (multiple importance sampling, power
  heuristic);
- a cosine-weighted bounce: its hit adds its emission (weighted the other way), a miss the sky;
- the throughput is multiplied by the albedo at the hit (Lambertian: its base colour, factor x
  texture); after `bounces` reflections a path ends, or, with Russian roulette, goes on with the
  chance of its albedo's largest component (at most 0.95), so that every bounce is counted
  without bias.

A ray that leaves the texel's point through a single-sided surface's back (the point is inside
a wall, or under a mesh that intersects its surface) counts against the point: bake.py keeps
only the points that are not inside anything.
"""

from __future__ import annotations

import dataclasses
import threading

import numpy as np

_OFFSET = 1e-5  # ray origins off the surface, in units of the scene's half-diagonal
_PATHS_PER_TASK = 256  # paths of one parallel task (paths differ in length: many small tasks balance)
EXACT_ROWS_PER_PATH = 8  # emitter triangles weighed exactly (kernels.exact_weights) per path of the point or texel


@dataclasses.dataclass(frozen=True)
class TraceOptions:
    """bounces : reflections traced in full (0: direct light only); roulette : then go on with
    Russian roulette (unbiased), else stop; max_depth : the paths' hard limit; sky : (3,) linear
    radiance of a uniform sky, or None; env : six cube faces (linear RGB, OpenGL order) or None;
    seed : the random numbers' seed."""

    bounces: int = 3
    roulette: bool = True
    max_depth: int = 64
    sky: tuple | None = None
    env: list | None = None
    seed: int = 0


class Tracer:
    """The scene made ready for tracing: its Embree scene and the kernels' arrays.

    scene : lightmap.scene.LightScene; options : TraceOptions.
    """

    def __init__(self, scene, options: TraceOptions, *, threads: int | None = None):
        from bakery.bake.rays import RayCaster
        from bakery.bake.surface import Surface
        from bakery.lightmap import kernels as K
        from bakery.mesh import face_normals

        self.scene = scene
        self.options = options
        mesh = scene.mesh
        self.mesh = mesh
        self.caster = RayCaster(mesh.vertices, mesh.faces, threads=threads)
        self.fn, area2 = face_normals(mesh.vertices, mesh.faces)
        self.area = 0.5 * area2
        self.two_sided = scene.double_sided()
        self.surface = Surface(mesh)
        self.rays = 0  # every ray cast
        self.path_rays = np.zeros(2, np.int64)  # the paths' shadow rays and bounce rays
        self._ld = np.zeros((0, 5))
        # one batch of paths at a time: the kernel is parallel already, and numba's threading layer may
        # not take launches from several threads at once (a bake's tiles run in threads)
        self._lock = threading.Lock()
        c = np.ascontiguousarray
        self.shading = self._shading()
        emitters = self._emitters()
        self.emitters = emitters
        row = np.full(mesh.n_faces, -1, np.int64) if emitters is None else emitters.row
        self.emits = row >= 0
        self.geo = K.Geometry(c(mesh.vertices, np.float64), c(mesh.faces, np.int64), c(mesh.normals, np.float64),
                              c(self.fn), c(_flat(mesh.normals, mesh.faces, self.fn)), c(self.two_sided),
                              c(self.emits), c(row), c(self.caster.center, np.float64),
                              float(1.0 / self.caster.scale), _OFFSET)
        if emitters is None:
            self.em = _no_emitters()
        else:  # each row's material: its emission factor and texture, read where a sample lands
            m = self.shading.material[emitters.faces]
            self.em = emitters.kernel_tuple(self.shading.emission[m], self.shading.emission_tex[m])
        self.lights = self._lights()
        self.sky = self._sky()
        # the final gather's (first pass's map, its whole texels, light-map UVs per face corner, near
        # distance per face), or None
        self.gather = None

    def close(self) -> None:
        self.caster.close()

    # -- the kernels' arrays --------------------------------------------------------------------

    def _shading(self):
        """Per material: albedo and emission factors, texture indices into one flat table."""
        from bakery.bake.mips import srgb_to_linear
        from bakery.io.materials import Material
        from bakery.lightmap.kernels import Shading

        mesh = self.mesh
        mats = list(mesh.materials) or [Material(name="")]
        material = mesh.material if mesh.material is not None else np.zeros(mesh.n_faces, np.int64)
        albedo = np.array([m.base_color[:3] for m in mats], np.float64).reshape(-1, 3)
        emission = np.array([m.emissive for m in mats], np.float64).reshape(-1, 3)
        tables, off, ws, hs = [], [], [], []
        color_tex = np.full(len(mats), -1, np.int64)
        emission_tex = np.full(len(mats), -1, np.int64)
        total = 0
        if mesh.uv is not None:
            for i, m in enumerate(mats):
                for slot, index in (("base_color", color_tex), ("emissive", emission_tex)):
                    if slot not in m.textures:
                        continue
                    img = srgb_to_linear(m.textures[slot].image()[:, :, :3]).astype(np.float32)
                    h, w = img.shape[:2]
                    index[i] = len(tables)
                    tables.append(img.reshape(-1, 3))
                    off.append(total)
                    ws.append(w)
                    hs.append(h)
                    total += h * w
        flat = np.concatenate(tables) if tables else np.zeros((1, 3), np.float32)
        uv = mesh.uv if mesh.uv is not None else np.zeros((len(mesh.vertices), 2))
        c = np.ascontiguousarray
        return Shading(c(material, np.int64), albedo, emission, color_tex, emission_tex, c(flat, np.float32),
                       np.array(off or [0], np.int64), np.array(ws or [1], np.int64), np.array(hs or [1], np.int64),
                       c(uv, np.float64))

    def _emitters(self):
        """The emissive triangles (emitters.EmitterSet), each with its mean emitted luminance."""
        from bakery.lightmap.emitters import EmitterSet

        faces = self.scene.emissive_faces
        if not len(faces):
            return None
        mats = self.mesh.materials
        mat = self.mesh.material[faces]
        mean = np.zeros((len(faces), 3))
        for m in np.unique(mat).tolist():
            mm = mats[m]
            e = np.asarray(mm.emissive, np.float64)
            if "emissive" in mm.textures and self.mesh.uv is not None:
                from bakery.bake.mips import srgb_to_linear

                e = e * srgb_to_linear(mm.textures["emissive"].image()[:, :, :3]).reshape(-1, 3).mean(axis=0)
            mean[mat == m] = e
        lum = np.maximum(mean @ np.array([0.2126, 0.7152, 0.0722]), 0.0)
        em = EmitterSet(self.mesh.vertices, self.mesh.faces, self.fn, self.area, faces, lum, self.two_sided)
        return em if em.k else None

    def _lights(self):
        from bakery.lightmap.kernels import Lights

        kinds = {"point": 0, "spot": 1, "directional": 2}
        L = self.scene.lights
        kind = np.array([kinds[x.kind] for x in L], np.int64)
        pos = np.array([x.position for x in L], np.float64).reshape(-1, 3)
        d = np.array([x.direction for x in L], np.float64).reshape(-1, 3)
        col = np.array([np.asarray(x.color, np.float64) * x.intensity for x in L]).reshape(-1, 3)
        cos_out = np.array([np.cos(x.outer) for x in L], np.float64)
        cos_in = np.array([np.cos(x.inner) for x in L], np.float64)
        return Lights(kind, pos, d, col, cos_out, cos_in, 4.0 * float(self.caster.scale))

    def _sky(self):
        from bakery.lightmap.kernels import Sky

        o = self.options
        if o.env is not None:
            size = max(f.shape[0] for f in o.env)
            faces = [_resize(f, size) for f in o.env]
            return Sky(2, np.zeros(3), np.ascontiguousarray(np.stack(faces), np.float32))
        if o.sky is not None:
            return Sky(1, np.asarray(o.sky, np.float64), np.zeros((6, 1, 1, 3), np.float32))
        return Sky(0, np.zeros(3), np.zeros((6, 1, 1, 3), np.float32))

    def visible(self, a: np.ndarray, to: np.ndarray, dist: np.ndarray) -> np.ndarray:
        """(n,) bool: nothing between points a (n, 3) and a + dist to (to unit, n, 3)."""
        if not len(a):
            return np.zeros(0, bool)
        self.rays += len(a)
        tfar = np.maximum(dist / self.caster.scale * (1.0 - 1e-4), 0.0).astype(np.float32)
        return ~self.caster.occluded_local(self.caster.to_local(a), to.astype(np.float32), tfar)

    # -- paths ----------------------------------------------------------------------------------------

    def load_kernels(self) -> None:
        """The path kernel made ready by a call with no paths (numba loads it from its disk cache,
        ~0.35 s in a new process, or compiles it on a first run): a bake times its tracing apart
        from that."""
        one = np.zeros((1, 3))
        none = np.zeros(1, np.int64)
        self.paths(one, one, one, none, none, none)

    def paths(self, x: np.ndarray, n: np.ndarray, ng: np.ndarray, key: np.ndarray, j0: np.ndarray,
              count: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Irradiance estimates at points, count[i] paths from point i, summed per point.

        x (m, 3) points; n (m, 3) unit shading normals; ng (m, 3) unit geometric normals on the
        same side; key (m,) int64 each point's texel; point i's paths are its texel's paths
        j0[i] .. j0[i] + count[i] - 1 (their numbers seed them and pick their low-discrepancy
        numbers at the first vertex).

        Returns per point (E (m, 3) float64 the sum of its paths' estimates, (m,) the sum of
        their luminances' squares, (m,) int64 how many of them left through the back of a
        single-sided surface at the first bounce: the point is inside something)."""
        import numba

        from bakery.lightmap import kernels as K

        o = self.options
        m = len(x)
        S, SQ, inside = np.zeros((m, 3)), np.zeros(m), np.zeros(m, np.int64)
        if not m:
            return S, SQ, inside
        c = np.ascontiguousarray
        j0, count = c(j0, np.int64), c(count, np.int64)
        need = int((j0 + count).max())
        if len(self._ld) < need:  # the first-vertex numbers, made once for the largest path count
            self._ld = K.ld_table(need)
        ld = self._ld
        xr, nr, rk, exact, floor = self._references(x, n, key, count)
        # parallel tasks of about _PATHS_PER_TASK paths each, whole points
        csum = np.cumsum(count)
        cuts = np.searchsorted(csum, np.arange(_PATHS_PER_TASK, int(csum[-1]), _PATHS_PER_TASK), side="right")
        bounds = np.unique(np.r_[0, cuts, m]).astype(np.int64)
        native = self.caster.native()
        rays = np.zeros((len(bounds) - 1, 2), np.int64)
        if self.gather is None:
            ge, ok, guv, near = np.zeros((1, 1, 3), np.float32), np.zeros((1, 1), np.uint8), np.zeros((1, 3, 2)), \
                np.zeros(1)
        else:
            ge, ok, guv, near = self.gather
        with self._lock:
            K.trace_paths(c(x, np.float64), c(n, np.float64), c(ng, np.float64), c(key, np.int64), xr, nr, rk, exact,
                          floor, j0, count, bounds, o.seed, ld, o.bounces, o.roulette, o.max_depth, self.geo,
                          self.shading, self.lights, self.em, self.sky, native.scene, native.intersect1,
                          native.occluded1, native.intersectk, native.occludedk, native.lanes, self.gather is not None,
                          c(ge, np.float32), c(ok, np.uint8), c(guv, np.float64), c(near, np.float64), S, SQ, inside,
                          rays, numba.get_num_threads())
        self.rays += int(rays.sum())
        self.path_rays += rays.sum(axis=0)
        return S, SQ, inside

    def _references(self, x, n, key, count):
        """Where a point's first vertex weighs the emitters from, exactly
        (kernels.exact_weights), where the emitters are few enough for the paths to pay for it,
        at most EXACT_ROWS_PER_PATH a path: from the point itself where its own paths pay,
        else from its texel's points' mean position and normal (per key, the same for all its
        points however they are split). Returns (XR (m, 3), NR (m, 3), RK (m,) the reference's
        key, exact, the share of the choice spread evenly over the rows: 0 from the point
        itself, kernels.EXACT_FLOOR from its texel's mean)."""
        from bakery.lightmap.kernels import EXACT_FLOOR

        k, m = self.em.k, len(key)
        if k and k <= EXACT_ROWS_PER_PATH * float(count.sum()) / m:
            return np.ascontiguousarray(x, np.float64), np.ascontiguousarray(n, np.float64), np.arange(m), True, 0.0
        keys, inv = np.unique(key, return_inverse=True)
        if not k or k > EXACT_ROWS_PER_PATH * float(count.sum()) / len(keys):
            return np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(m, np.int64), False, 0.0
        w = np.bincount(inv, minlength=len(keys)).astype(np.float64)
        xr = np.stack([np.bincount(inv, weights=x[:, j], minlength=len(keys)) for j in range(3)], 1) / w[:, None]
        nr = np.stack([np.bincount(inv, weights=n[:, j], minlength=len(keys)) for j in range(3)], 1)
        ln = np.linalg.norm(nr, axis=1)
        first = np.zeros(len(keys), np.int64)
        first[inv[::-1]] = np.arange(m)[::-1]  # each key's first point
        nr = np.where(ln[:, None] > 1e-6, nr / np.maximum(ln, 1e-300)[:, None], n[first])
        return np.ascontiguousarray(xr[inv]), np.ascontiguousarray(nr[inv]), inv.astype(np.int64), True, EXACT_FLOOR


def _flat(normals: np.ndarray, faces: np.ndarray, fn: np.ndarray) -> np.ndarray:
    """(F,) bool: the faces whose corners' normals are all their face normal (within 0.003
    degrees): their shading normal is the face's, with no interpolation to do."""
    vn = normals[faces]  # (F, 3, 3)
    ln = np.linalg.norm(vn, axis=2)
    cos = np.einsum("fkj,fj->fk", vn, fn) / np.maximum(ln, 1e-300)
    return (cos > 1.0 - 1e-9).all(axis=1) & (np.linalg.norm(fn, axis=1) > 0)


def _no_emitters():
    from bakery.lightmap.kernels import Emitters

    z3 = np.zeros((0, 3))
    return Emitters(0, np.zeros(0, np.int64), np.zeros((0, 3, 3)), z3, np.zeros(0), np.zeros(0), np.zeros(0, bool),
                    np.zeros(0), np.zeros(1, np.int64), z3, np.zeros(0), z3, np.zeros(0), np.zeros(0), np.zeros(0),
                    np.zeros(0, bool), np.zeros(0, np.int64), False, 1, np.zeros(1), np.zeros(0), z3, z3,
                    np.zeros(0, np.int64))


def _resize(img: np.ndarray, size: int) -> np.ndarray:
    """A cube face at size x size (nearest), so the six stack into one array."""
    h, w = img.shape[:2]
    if h == size and w == size:
        return img[:, :, :3]
    i = (np.arange(size) * h // size).clip(0, h - 1)
    jx = (np.arange(size) * w // size).clip(0, w - 1)
    return img[i][:, jx, :3]
