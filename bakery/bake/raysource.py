"""Where each sample's ray starts, which way it goes and how far it may search: the one place
that decides it, for every kind of ray source.

- ``low``: along the low's own interpolated normals, as they are (split at hard edges, so the
  rays of the two faces of an edge part and each face wraps the whole bevel).
- ``smooth``: along the low's normals averaged, angle-weighted, over every corner at the same
  position (of the same part), so the rays of both sides of a hard edge meet. On a low whose
  normals are already smooth this is ``low`` itself.
- ``cage``: from the cage point with the sample's barycentrics (the cage is the low with its
  vertices moved: same faces, same corners, same order) towards and past the low point.

Whatever the rays follow, the maps are encoded in the low's own frames. Every source searches
the segment from the low point P out to ``front`` along the ray direction d and in to ``rear``
behind it, and keeps the hit closest to P (rays.py); a cage sets ``front`` per sample to the
distance from P to its cage point, which makes a cage pushed out by D along the smooth normals
bake what ``smooth`` does with ``front = D``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bakery.bake.encode import dot3
from bakery.config import RayNormals
from bakery.errors import InputError
from bakery.mesh import Mesh, corner_angles, face_normals, pair_labels, weld_labels, weld_positions


@dataclasses.dataclass(frozen=True)
class RaySource:
    """How a bake's rays are made.

    kind : "low normals", "smooth normals" or "cage"
    corners : (F, 3, 3) float64 per-corner vectors interpolated at each sample with the low's
        attributes: smooth normals (kind "smooth normals") or cage positions ("cage"); None
        when the rays follow the low's own normals
    split_corners : corners whose smooth direction differs from their own normal (hard edges)
    open_vertices : low positions where the cage is split (its corners there are apart)
    """

    kind: str
    corners: np.ndarray | None = None
    split_corners: int = 0
    open_vertices: int = 0

    @property
    def is_cage(self) -> bool:
        return self.kind == "cage"

    def rays(self, P: np.ndarray, N: np.ndarray, X: np.ndarray | None) -> tuple[np.ndarray, np.ndarray,
                                                                                 np.ndarray | None]:
        """Ray directions of samples, components first.

        P, N : (3, n) float64 low points and interpolated (unnormalized) low normals;
        X : (3, n) the interpolated `corners` (None when there are none).
        Returns (dirs (3, n) unit vectors, usable (n,) bool: the sample has a low normal and a
        direction, front (n,) float64 per-sample search distance outward for a cage, else None).
        """
        nlen = np.sqrt(dot3(N, N))
        usable = nlen > 0
        own = N / np.where(usable, nlen, 1.0)
        if X is None:
            return own, usable, None
        v = X - P if self.is_cage else X
        vlen = np.sqrt(dot3(v, v))
        have = vlen > 0
        # no direction of its own (a cage point on the low point, opposite smooth normals
        # cancelling): the low's own normal
        dirs = np.where(have, v / np.where(have, vlen, 1.0), own)
        return dirs, usable, (np.where(have, vlen, 0.0) if self.is_cage else None)


def smooth_corner_normals(low: Mesh, part: np.ndarray | None = None) -> np.ndarray:
    """(F, 3, 3) the low's normals averaged, angle-weighted, over every corner at the same
    position (and of the same part, when `part` (F,) is given); a corner whose neighbours'
    normals cancel keeps its own."""
    own = low.normals[low.faces]
    label = weld_labels(low.vertices)[low.faces].reshape(-1)
    if part is not None:
        # corners of different parts never average: one label per (position, part)
        label = pair_labels(label, np.repeat(part, 3))
    angle = corner_angles(low.vertices, low.faces).reshape(-1)
    flat = own.reshape(-1, 3)
    acc = np.empty((3, int(label.max()) + 1))
    for k in range(3):  # bincount per component: deterministic, faster than np.add.at
        acc[k] = np.bincount(label, weights=angle * flat[:, k], minlength=acc.shape[1])
    s = acc[:, label]
    length = np.sqrt(dot3(s, s))
    ok = length > 1e-12
    out = np.where(ok, s / np.where(ok, length, 1.0), flat.T)
    return np.ascontiguousarray(out.T).reshape(-1, 3, 3)


def cage_corners(low: Mesh, cage: Mesh) -> tuple[np.ndarray, int]:
    """(F, 3, 3) cage positions of the low's corners, and the number of low positions where
    the cage is open (split). The cage must have the low's faces, corners and order.

    Raises InputError when the face counts differ, or when the cage joins corners that are
    apart on the low (its faces do not follow the low's).
    """
    if cage.n_faces != low.n_faces:
        raise InputError(f"cage {cage.name} has {cage.n_faces} triangles and the low {low.name} has {low.n_faces}: "
                         "a cage is the low with its vertices moved (the same faces, corners and order)")
    _, wl = weld_positions(low.vertices)
    _, wc = weld_positions(cage.vertices)
    lo = wl[low.faces].reshape(-1)
    ca = wc[cage.faces].reshape(-1)
    pairs = np.unique(lo * (int(ca.max()) + 1) + ca)
    lo_of_pair, ca_of_pair = pairs // (int(ca.max()) + 1), pairs % (int(ca.max()) + 1)
    joined = int((np.bincount(ca_of_pair) > 1).sum())
    if joined:
        raise InputError(f"cage {cage.name} does not follow the low's faces: {joined} of its vertices join corners "
                         "that are apart on the low (a cage is the low with its vertices moved: the same faces, "
                         "corners and order)")
    opened = int((np.bincount(lo_of_pair) > 1).sum())
    return cage.vertices[cage.faces], opened


def make_ray_source(low: Mesh, ray_normals: RayNormals, cage: Mesh | None = None,
                    part: np.ndarray | None = None) -> RaySource:
    """The ray source of a bake: the cage when one is given, else the chosen normals. Smooth
    normals that equal the low's own everywhere are the low's own (no extra work per sample)."""
    if cage is not None:
        corners, opened = cage_corners(low, cage)
        return RaySource("cage", corners, open_vertices=opened)
    if ray_normals is RayNormals.LOW:
        return RaySource("low normals")
    smooth = smooth_corner_normals(low, part)
    own = low.normals[low.faces]
    differ = np.abs(smooth - own).max(axis=2) > 1e-12
    if not differ.any():
        return RaySource("smooth normals")  # already smooth: the same rays as the low's own
    return RaySource("smooth normals", smooth, split_corners=int(differ.sum()))


def pushed_cage(low: Mesh, source: RaySource, front) -> np.ndarray:
    """(F, 3, 3) the cage that bakes what `source` does with search distance `front` outward (a
    scalar, or (F,) per triangle): each corner moved out by front along its ray direction (its
    smooth normal, or its own normal)."""
    dirs = low.normals[low.faces] if source.corners is None else source.corners
    dirs = dirs / np.maximum(np.linalg.norm(dirs, axis=2, keepdims=True), 1e-300)
    reach = np.asarray(front, dtype=np.float64)
    return low.vertices[low.faces] + (reach[:, None, None] if reach.ndim else reach) * dirs


def random_points(low: Mesh, samples: int, seed: int = 0, faces: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Area-uniform random points on the low (or on its triangles `faces`): (face (n,), bary (n, 3))."""
    rng = np.random.default_rng(seed)
    pool = np.arange(low.n_faces) if faces is None else np.asarray(faces)
    _, area = face_normals(low.vertices, low.faces[pool])
    if not (area > 0).any():
        return np.zeros(0, np.int64), np.zeros((0, 3))
    f = pool[rng.choice(len(area), size=samples, p=area / area.sum())]
    r1, r2 = rng.random(samples), rng.random(samples)
    s = np.sqrt(r1)
    return f, np.stack([1 - s, s * (1 - r2), s * r2], axis=1)


def _random_rays(low: Mesh, source: RaySource, samples: int, seed: int, faces: np.ndarray | None):
    """The bake's rays at area-uniform random points of the low: (points (n, 3), dirs (n, 3),
    per-ray front or None), or None when the triangles have no area."""
    face, bary = random_points(low, samples, seed, faces)
    if len(face) == 0:
        return None
    pts = np.einsum("nk,nkj->nj", bary, low.vertices[low.faces[face]])
    nrm = np.einsum("nk,nkj->nj", bary, low.normals[low.faces[face]])
    X = None if source.corners is None else np.einsum("nk,nkj->nj", bary, source.corners[face]).T
    dirs, _, front = source.rays(pts.T, nrm.T, X)
    return pts, np.ascontiguousarray(dirs.T), front


def deviation(low: Mesh, source: RaySource, cast, *, search: float, samples: int = 100_000, seed: int = 0,
              faces: np.ndarray | None = None) -> dict:
    """Distance from the low surface to the high along the bake's rays, at random points.

    cast : (origins (n, 3), dirs (n, 3), front, rear) -> rays.Hits, the high's scene.
    search : how far to look each way, mesh units; faces : measure on these low triangles only.
    Returns mean, p99, max (mesh units), the fraction of points with no hit within search, and
    the number of points.
    """
    rays = _random_rays(low, source, samples, seed, faces)
    if rays is None:
        return {"mean": 0.0, "p99": 0.0, "max": 0.0, "miss_fraction": 1.0, "samples": 0}
    pts, dirs, front = rays
    hits = cast(pts, dirs, search if front is None else front, search)
    d = np.abs(hits.distance[hits.hit])
    if d.size == 0:
        return {"mean": 0.0, "p99": 0.0, "max": 0.0, "miss_fraction": 1.0, "samples": samples}
    return {"mean": float(d.mean()), "p99": float(np.percentile(d, 99)), "max": float(d.max()),
            "miss_fraction": float(1 - hits.hit.mean()), "samples": samples}


def reach(low: Mesh, source: RaySource, cast, *, search: float, samples: int = 100_000, seed: int = 0,
          faces: np.ndarray | None = None) -> tuple[float | None, float | None]:
    """How far outward and inward the high lies from the low along the bake's rays: the largest
    distance of the hits each way at random points of the low, searching `search` each way
    (None for a side where nothing was hit). What --front / --rear would have to be."""
    rays = _random_rays(low, source, samples, seed, faces)
    if rays is None:
        return None, None
    pts, dirs, front = rays
    hits = cast(pts, dirs, search if front is None else front, search)
    d = hits.distance[hits.hit]
    out, inn = d[d >= 0], -d[d < 0]
    return (float(out.max()) if out.size else None), (float(inn.max()) if inn.size else None)
