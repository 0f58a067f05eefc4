"""Meshes: the array container every stage uses, loading (numpy readers for plain PLY, OBJ and
glTF files, trimesh for everything else), validation.

A :class:`Mesh` is indexed triangles with optional per-vertex attributes. Vertices are
split wherever an attribute is discontinuous (as OBJ and glTF loaders deliver them), so an
attribute array has one row per vertex. UVs follow the OBJ convention (origin bottom-left);
glTF's flipped V is converted by the loader (readers.py or trimesh) and nowhere else.
"""

from __future__ import annotations

import dataclasses
import io
import logging
import os
from typing import Optional

import numpy as np

from bakery.bake.mips import srgb_to_linear
from bakery.errors import InputError

log = logging.getLogger(__name__)

SUPPORTED_SUFFIXES = (".obj", ".glb", ".gltf", ".ply", ".fbx", ".stl", ".off")


@dataclasses.dataclass(frozen=True)
class Mesh:
    """Indexed triangle mesh.

    Attributes
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int64, indices into vertices
    normals : (V, 3) float64 unit vectors, or None when the file had none
    uv : (V, 2) float64, OBJ convention (v up), or None
    tangents : (V, 4) float64 xyz + sign, only when the file supplied them (glTF TANGENT)
    colors : (V, 3) float64 linear-light vertex colours in [0, 1], when the file has them
    texture : (H, W, 3) float32 sRGB base-colour texture (glTF baseColorTexture, OBJ map_Kd),
        row 0 at the top, when the file names one
    name : where it came from, for messages
    part : (F,) int64 the named part of each face (an index into part_names), or None: OBJ
        objects (`o`, or `g` groups in a file without objects), glTF nodes (mesh names where
        nodes are unnamed)
    part_names : tuple of str, the parts' names ("" for an unnamed part)
    material : (F,) int64 each face's material (an index into materials), or None when the
        file names none: glTF materials, OBJ `usemtl`
    materials : tuple of materials.Material
    uv1 : (V, 2) float64 a second UV set (glTF TEXCOORD_1: light-map UVs), OBJ convention, or None
    source : what reading the file did beyond its data (an FBX's unit scale and axes), for the report
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: Optional[np.ndarray] = None
    uv: Optional[np.ndarray] = None
    tangents: Optional[np.ndarray] = None
    name: str = "mesh"
    colors: Optional[np.ndarray] = None
    texture: Optional[np.ndarray] = None
    part: Optional[np.ndarray] = None
    part_names: tuple = ()
    material: Optional[np.ndarray] = None
    materials: tuple = ()
    uv1: Optional[np.ndarray] = None
    source: dict = dataclasses.field(default_factory=dict, compare=False)

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    def corners(self, attr: np.ndarray) -> np.ndarray:
        """Per-corner view of a per-vertex attribute: (F, 3, k)."""
        return attr[self.faces]

    def bounds(self, faces: np.ndarray | None = None) -> np.ndarray:
        """(2, 3) float64 min and max corner of the bounding box of referenced vertices (of the
        triangles `faces` (k,) only, when given)."""
        f = self.faces if faces is None else self.faces[np.asarray(faces, dtype=np.int64)]
        if f.size:
            mask = np.zeros(len(self.vertices), dtype=bool)
            mask[f.reshape(-1)] = True
            used = self.vertices if mask.all() else self.vertices[mask]
        else:
            used = self.vertices
        return np.stack([used.min(axis=0), used.max(axis=0)])

    def diagonal(self, faces: np.ndarray | None = None) -> float:
        """Length of the bounding box's diagonal (of the triangles `faces` only, when given)."""
        b = self.bounds(faces)
        return float(np.linalg.norm(b[1] - b[0]))


def weld_positions(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of identical positions.

    Returns
    -------
    unique : (U, 3) float64 the distinct positions
    inverse : (V,) int64 index of each vertex's position in unique
    """
    # +0.0 turns -0.0 into 0.0 so that both weld
    unique, inverse = np.unique(np.asarray(vertices, dtype=np.float64) + 0.0, axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)


def pair_labels(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) int64 dense labels of the distinct pairs (a[i], b[i]) of non-negative integers (n,):
    equal pairs, equal labels (e.g. a welded position and a part: one label per position per part)."""
    a, b = np.asarray(a, np.int64), np.asarray(b, np.int64)
    _, label = np.unique(a * (int(b.max()) + 1) + b, return_inverse=True)
    return label.reshape(-1)


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals (F, 3) float64 (zero for degenerate faces) and twice the areas (F,)."""
    n = face_cross(vertices, faces)
    length = np.sqrt(np.einsum("ij,ij->i", n, n))
    safe = np.where(length > 0, length, 1.0)
    return n / safe[:, None], length


def zero_area_faces(vertices: np.ndarray, faces: np.ndarray, *, chunk: int = 1 << 16) -> np.ndarray:
    """(F,) bool: triangles of zero (or non-finite) 3D area, computed in chunks so that the
    temporaries stay small whatever the mesh size."""
    out = np.empty(len(faces), dtype=bool)
    for lo in range(0, len(faces), chunk):
        _, length = face_normals(vertices, faces[lo:lo + chunk])
        out[lo:lo + chunk] = ~(length > 0)
    return out


def mix64(z: np.ndarray) -> np.ndarray:
    """splitmix64's finalizer on uint64 (n,): every input bit moves every output bit, so
    coordinates whose low bits are all zero (float32 values widened) still hash apart."""
    with np.errstate(over="ignore"):
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))


def weld_labels(vertices: np.ndarray) -> np.ndarray:
    """(V,) int64 dense labels of positions: equal positions, equal labels (-0.0 equals 0.0).

    The same grouping as weld_positions' inverse, numbered in the order of each group's first
    vertex (so an already welded mesh gets 0, 1, 2, ...) but after a hash collision:
    row_labels of the float64 positions."""
    return row_labels(np.asarray(vertices, dtype=np.float64))


def row_labels(rows: np.ndarray) -> np.ndarray:
    """(n,) int64 dense labels of the rows of a float32 or float64 array (n, k): bit-equal rows
    (after -0.0 -> 0.0), equal labels, numbered in the order of each group's first row.

    Found by sorting one 64-bit hash per row rather than the rows themselves (a tenth of the
    time on millions of rows); every group is checked against its first member, and a hash
    collision falls back to the exact row sort (whose labels are numbered in the rows' sorted
    order instead: the same grouping)."""
    v = np.asarray(rows)
    if len(v) == 0:
        return np.zeros(0, np.int64)
    word = np.uint64 if v.dtype == np.float64 else np.uint32
    piece = 1 << 16  # rows at a time: small temporaries, no page faults of whole-mesh copies
    h = np.empty(len(v), np.uint64)
    for a in range(0, len(v), piece):
        bits = (v[a:a + piece] + v.dtype.type(0.0)).view(word).astype(np.uint64)  # +0.0: -0.0 -> 0.0
        acc = mix64(bits[:, 0])
        for k in range(1, v.shape[1]):
            acc = mix64(acc ^ bits[:, k])
        h[a:a + piece] = acc
    order = np.argsort(h)
    sorted_h = h[order]
    start = np.empty(len(h), bool)
    start[0] = True
    np.not_equal(sorted_h[1:], sorted_h[:-1], out=start[1:])
    group = np.empty(len(h), np.int64)
    group[order] = np.cumsum(start) - 1
    # number the groups in the order of their first row, so that faces near each other in
    # the file have labels near each other (smooth_vertex_normals sums them in windows)
    first = np.minimum.reduceat(order, np.flatnonzero(start))
    is_first = np.zeros(len(h), bool)
    is_first[first] = True
    rank = np.cumsum(is_first) - 1
    label = rank[first[group]]
    zero = v.dtype.type(0.0)
    for a in range(0, len(v), piece):
        if not np.array_equal(v[first[group[a:a + piece]]] + zero, v[a:a + piece] + zero):
            exact = np.ascontiguousarray(v + zero)
            keys = exact.view(np.dtype((np.void, exact.dtype.itemsize * exact.shape[1]))).reshape(-1)
            return np.unique(keys, return_inverse=True)[1].reshape(-1).astype(np.int64)
    return label


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    n = np.empty_like(a)
    n[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    n[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    n[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return n


def face_cross(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) float64 cross((v1 - v0), (v2 - v0)) of each triangle: twice its area along its normal."""
    v0, v1, v2 = (np.take(vertices, faces[:, k], axis=0) for k in range(3))
    return _cross(v1 - v0, v2 - v0)


def _face_geometry(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cross (F, 3) as face_cross, twice the areas (F,), interior angles (F, 3)).

    Angles are atan2(|e1 x e2|, e1 . e2) at each corner (|e1 x e2| is twice the area at every
    corner): exact for slivers, where arccos of the cosine loses digits; 0 at a corner with a
    zero edge."""
    v0, v1, v2 = (np.take(vertices, faces[:, k], axis=0) for k in range(3))
    e0, e1, e2 = v1 - v0, v2 - v1, v0 - v2
    cross = _cross(e0, -e2)
    twice_area = np.sqrt(np.einsum("ij,ij->i", cross, cross))
    dots = np.stack([-np.einsum("ij,ij->i", e0, e2), -np.einsum("ij,ij->i", e1, e0),
                     -np.einsum("ij,ij->i", e2, e1)], axis=1)
    angle = np.arctan2(np.broadcast_to(twice_area[:, None], dots.shape), dots)
    zero_edge = np.stack([~(np.einsum("ij,ij->i", e, e) > 0) for e in (e0, e1, e2)], axis=1)
    dead = zero_edge | np.roll(zero_edge, 1, axis=1)
    return cross, twice_area, np.where(dead, 0.0, angle)


def corner_angles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) float64 interior angle of each triangle at each corner (0 where an edge is zero)."""
    return _face_geometry(vertices, faces)[2]


def smooth_vertex_normals(vertices: np.ndarray, faces: np.ndarray, part: np.ndarray | None = None,
                          *, chunk: int = 1 << 20, piece: int = 1 << 16) -> np.ndarray:
    """Angle-weighted vertex normals over welded positions (as Blender computes them).

    vertices : (V, 3) float64, faces : (F, 3) int; part : (F,) int, optional: positions weld only
    within a part (separate objects never share a normal). Returns (V, 3) float64 unit normals
    (a vertex whose faces are all degenerate gets +Z). The geometry is computed `piece` faces at
    a time into one reused buffer, summed per position `chunk` faces at a time: on highs of
    millions of triangles, arrays of F rows cost more in first-touch page faults than in
    arithmetic.
    """
    weld = weld_labels(vertices)
    if part is not None and len(faces):
        # one label per (position, part of the vertex's faces)
        vpart = np.zeros(len(vertices), np.int64)
        vpart[faces.reshape(-1)] = np.repeat(np.asarray(part, np.int64), 3)
        weld = pair_labels(weld, vpart)
    n_labels = int(weld.max()) + 1 if weld.size else 0
    acc = np.zeros((3, n_labels))
    weights = np.empty((3, min(chunk, len(faces)), 3))
    for lo in range(0, len(faces), chunk):
        hi = min(lo + chunk, len(faces))
        for a in range(lo, hi, piece):
            f = faces[a:min(a + piece, hi)]
            cross, twice_area, angle = _face_geometry(vertices, f)
            fn = cross / np.where(twice_area > 0, twice_area, 1.0)[:, None]
            np.multiply(angle[None], fn.T[:, :, None], out=weights[:, a - lo:a - lo + len(f)])
        label = weld[faces[lo:hi]].reshape(-1)
        # the window of labels this chunk touches (narrow when the file is in any sensible order)
        first, last = int(label.min()), int(label.max()) + 1
        for k in range(3):  # bincount per component: deterministic, faster than np.add.at
            acc[k, first:last] += np.bincount(label - first, weights=weights[k, :hi - lo].reshape(-1),
                                              minlength=last - first)
    out = np.empty((len(vertices), 3))
    for a in range(0, len(vertices), piece):
        n = acc[:, weld[a:a + piece]]
        length = np.sqrt(np.einsum("ij,ij->j", n, n))
        ok = length > 0
        out[a:a + piece] = np.where(ok, n / np.where(ok, length, 1.0), np.array([[0.0], [0.0], [1.0]])).T
    return out


def _normalize_rows(a: np.ndarray) -> tuple[np.ndarray, int]:
    """Unit rows and the number of rows that were zero (left as +Z)."""
    length = np.linalg.norm(a, axis=1)
    bad = ~(length > 0)
    out = a / np.where(bad, 1.0, length)[:, None]
    out[bad] = (0.0, 0.0, 1.0)
    return out, int(bad.sum())


def validate(mesh: Mesh, *, need_uv: bool = False, what: str = "mesh") -> Mesh:
    """Check a mesh at the boundary; raise InputError naming what is wrong."""
    v, f = mesh.vertices, mesh.faces
    name = mesh.name
    if v.ndim != 2 or v.shape[1] != 3:
        raise InputError(f"{what} {name}: vertices must have shape (n, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3:
        raise InputError(f"{what} {name}: faces must have shape (n, 3), got {f.shape}")
    if f.shape[0] == 0 or v.shape[0] == 0:
        raise InputError(f"{what} {name}: has no triangles")
    if f.min() < 0 or f.max() >= v.shape[0]:
        raise InputError(
            f"{what} {name}: face indices out of range [0, {v.shape[0]}): found {int(f.min())}..{int(f.max())}"
        )
    if not np.isfinite(v).all():
        raise InputError(f"{what} {name}: {int((~np.isfinite(v)).any(axis=1).sum())} vertices have NaN or Inf coordinates")
    if mesh.uv is not None and not np.isfinite(mesh.uv).all():
        raise InputError(f"{what} {name}: UVs contain NaN or Inf")
    if need_uv and mesh.uv is None:
        raise InputError(f"{what} {name}: has no UV coordinates (texture coordinates are required)")
    if mesh.normals is not None and not np.isfinite(mesh.normals).all():
        raise InputError(f"{what} {name}: normals contain NaN or Inf")
    return mesh


def _singular(lin: np.ndarray) -> bool:
    """Whether a 3x3 transform flattens space (a scale of 0 along some direction)."""
    sv = np.linalg.svd(lin, compute_uv=False)
    return not sv[0] > 0 or sv[-1] <= 1e-12 * sv[0]


def _trimesh_parts(path: str, gltf_tangents: list):
    """Load a file with trimesh and yield (part, 4x4 transform) for every mesh instance; a part
    is a dict of vertices, faces, normals, uv, tangents, colors (sRGB 0..1), each None if absent,
    and name (the scene node's: an OBJ object or group, a glTF node)."""
    import trimesh  # heavy import, only when loading

    split = {}
    if path.lower().endswith(".obj"):  # one geometry per object (or group), named after it
        with open(path, "rb") as fh:
            has_objects = any(ln.startswith(b"o ") for ln in fh)
        split = {"split_objects": True, "split_groups": not has_objects}
    try:
        loaded = trimesh.load(path, force="scene", process=False, **split)
    except Exception as exc:  # trimesh raises many kinds; all mean "could not read it"
        from bakery.io.diagnose import problem

        ext = os.path.splitext(path)[1].lstrip(".").upper() or "mesh"
        # what is wrong in the file's own terms; never the parser's exception text
        msg = problem(path) or f"not a readable {ext} file (its contents do not follow the {ext} format)"
        raise InputError(f"cannot read {path}: {msg}") from exc
    graph = loaded.graph
    for node in graph.nodes_geometry:
        transform, geom_name = graph[node]
        geom = loaded.geometry.get(geom_name)
        if not isinstance(geom, trimesh.Trimesh):
            continue
        v = np.asarray(geom.vertices, dtype=np.float64)
        # normals as the file stored them; trimesh keeps loaded normals in its cache
        n = geom._cache.cache.get("vertex_normals") if hasattr(geom, "_cache") else None
        uv = getattr(geom.visual, "uv", None) if geom.visual is not None else None
        t = geom.vertex_attributes.get("tangent") if hasattr(geom, "vertex_attributes") else None
        if t is None and gltf_tangents:
            # trimesh does not keep glTF TANGENT: take it from the primitive with these positions
            raw = np.asarray(geom.vertices, dtype=np.float32)
            for pos, tan in gltf_tangents:
                if pos.shape == raw.shape and np.array_equal(pos, raw):
                    t = tan
                    break
        vc = None
        if geom.visual is not None and getattr(geom.visual, "kind", None) == "vertex":
            vc = np.asarray(geom.visual.vertex_colors, dtype=np.float64)[:, :3] / 255.0
        material = getattr(getattr(geom.visual, "material", None), "name", None) if geom.visual is not None else None
        part = {"vertices": v, "faces": np.asarray(geom.faces, dtype=np.int64),
                "normals": None if n is None else np.asarray(n, dtype=np.float64),
                "uv": None if uv is None else np.asarray(uv, dtype=np.float64)[:, :2],
                "tangents": t, "colors": vc, "name": str(node),
                "material_name": material if isinstance(material, str) else None}
        yield part, np.asarray(transform, dtype=np.float64)


def load_mesh(path: str | os.PathLike, *, what: str = "mesh", texture: bool = True, uv_set=None) -> Mesh:
    """Load OBJ, GLB/glTF, PLY (and STL, OFF) into one Mesh: scene nodes flattened with their
    transforms, polygons triangulated, per-vertex normals and UVs kept as stored. Plain binary
    PLY, OBJ and glTF files are read by numpy (readers.py), everything else by trimesh.

    texture : read the base-colour texture the file names (decoding it can take longer than the
    geometry; only a colour bake needs it).
    uv_set : the UV set that is the mesh's UVs: None the first; an index (glTF: 0 TEXCOORD_0,
    1 TEXCOORD_1; FBX: its sets in order) or an FBX UV set's name.

    Raises InputError for a missing, unreadable, empty or invalid file.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise InputError(f"{what} file not found: {path}")
    if os.path.splitext(path)[1].lower() not in SUPPORTED_SUFFIXES:
        raise InputError(f"{what} {path}: unsupported format (expected one of {', '.join(SUPPORTED_SUFFIXES)})")
    gltf = None
    if path.lower().endswith((".glb", ".gltf")):
        from bakery.io.diagnose import problem

        bad = problem(path)  # references, sizes, URIs, cycles: before anything is read
        if bad:
            raise InputError(f"{what} {path}: {bad}")
        try:
            gltf = _gltf_document(path)  # read once: geometry, TANGENT and textures
        except Exception:  # trimesh reports an unreadable file itself
            gltf = None
    source: dict = {}
    if path.lower().endswith(".fbx"):
        from bakery.io.fbx import fbx_parts

        parts, fbx_info = fbx_parts(path, uv_set=uv_set, what=what)
        source = {"format": "fbx", **fbx_info}
    else:
        parts = _read_plain(path, gltf)
    if parts is None:
        try:
            tangents = _gltf_tangents(gltf) if gltf is not None else []
        except (KeyError, IndexError, TypeError, ValueError):
            tangents = []  # a malformed document: trimesh says what is wrong with it
        parts = _trimesh_parts(path, tangents)
    verts, faces, norms, uvs, uv1s, tans, cols, labels, mats = [], [], [], [], [], [], [], [], []
    names: dict[str, int] = {}  # part name -> index, in the order first seen
    mat_names: dict[str, int] = {}  # material name -> index, likewise
    gltf_mats = None
    offset = 0
    have = dict.fromkeys(("normals", "uv", "uv1", "tangents", "colors"), True)
    for part, transform in parts:
        v, f = part["vertices"], part["faces"]
        if f.size == 0:
            continue
        if f.min() < 0 or f.max() >= len(v):
            raise InputError(f"{what} {path}: face indices out of range [0, {len(v)})")
        for key in have:  # an attribute is kept when every part has it
            have[key] &= part.get(key) is not None and len(part[key]) == len(v)
        lin = transform[:3, :3]
        if not np.isfinite(transform).all() or np.abs(transform).max() > 1e150 or _singular(lin):
            raise InputError(f"{what} {path}: node {part.get('name') or '(unnamed)'!r} has a transform that is "
                             "not invertible (a scale of 0, or numbers beyond float range)")
        if v.size and not np.isfinite(v).all():
            raise InputError(f"{what} {path}: vertex positions contain NaN or Inf")
        if v.size and np.abs(v).max() > 1e150:
            raise InputError(f"{what} {path}: vertex coordinates reach {np.abs(v).max():.3g}, beyond what a bake can "
                             "square and add (at most 1e150)")
        moved = not np.array_equal(transform, np.eye(4))
        if moved:
            v = v @ lin.T + transform[:3, 3]
        flip = np.linalg.det(lin) < 0
        if have["normals"]:
            norms.append(part["normals"] @ np.linalg.inv(lin) if moved else part["normals"])  # inverse-transpose
        if have["uv"]:
            uvs.append(part["uv"])
        if have["uv1"]:
            uv1s.append(part["uv1"])
        if have["tangents"]:
            t = np.asarray(part["tangents"], dtype=np.float64).copy()
            t[:, :3] = t[:, :3] @ lin.T
            if flip:
                t[:, 3] = -t[:, 3]
            tans.append(t)
        if have["colors"]:
            cols.append(srgb_to_linear(part["colors"]))
        if flip:
            f = f[:, ::-1]
        # each face's part: its own (OBJ objects), else the node's name (glTF, trimesh's scenes)
        if "part" in part:
            local = part["part_names"]
            index = np.full(len(local), -1, np.int64)
            for i in np.unique(part["part"]).tolist():  # only the parts that have faces
                index[i] = names.setdefault(local[i], len(names))
            labels.append(index[part["part"]])
        else:  # one part: its label, spelled out only if the mesh turns out to have names
            labels.append((len(f), names.setdefault(part.get("name") or "", len(names))))
        # each face's material, by name: OBJ usemtl, a glTF primitive's material, trimesh's
        if "material" in part:
            local = part["material_names"]
            index = np.array([mat_names.setdefault(n, len(mat_names)) if n else -1 for n in local], np.int64)
            mats.append(index[part["material"]])
        else:
            name = part.get("material_name")
            if part.get("gltf_material") is not None and gltf is not None:
                from bakery.io.materials import gltf_materials

                gltf_mats = gltf_mats if gltf_mats is not None else gltf_materials(*gltf, path)
                k = part["gltf_material"]
                name = gltf_mats[k].name if 0 <= k < len(gltf_mats) else None
            mats.append(np.full(len(f), mat_names.setdefault(name, len(mat_names)) if name else -1, np.int64))
        verts.append(v)
        faces.append(f + offset if offset else f)
        offset += len(v)
    if not faces:
        raise InputError(f"{what} {path}: contains no triangles")
    join = lambda arrays: arrays[0] if len(arrays) == 1 else np.concatenate(arrays)  # noqa: E731
    named = any(names)  # a file of one unnamed part has no parts to speak of
    if named:
        labels = [lab if isinstance(lab, np.ndarray) else np.full(lab[0], lab[1], np.int64) for lab in labels]
    mesh = Mesh(
        vertices=join(verts),
        faces=join(faces),
        normals=_normalize_rows(join(norms))[0] if have["normals"] else None,
        uv=join(uvs) if have["uv"] else None,
        uv1=join(uv1s) if have["uv1"] else None,
        tangents=join(tans) if have["tangents"] else None,
        colors=join(cols) if have["colors"] else None,
        # (a file with materials gives its textures through them, decoded when asked for)
        texture=file_texture(path, "baseColorTexture", gltf=gltf) if texture and not mat_names else None,
        name=path,
        part=join(labels) if named else None,
        part_names=tuple(names) if named else (),
    )
    if mat_names:
        mesh = dataclasses.replace(mesh, material=join(mats), materials=_materials(path, mat_names, gltf_mats))
    if source:
        mesh = dataclasses.replace(mesh, source=source)
    if uv_set is not None and not path.lower().endswith(".fbx") and str(uv_set) != "0":
        if str(uv_set) == "1" and mesh.uv1 is not None:
            mesh = dataclasses.replace(mesh, uv=mesh.uv1)
        else:
            have = "TEXCOORD_0 and TEXCOORD_1" if mesh.uv1 is not None else ("one" if mesh.uv is not None else "none")
            raise InputError(f"{what} {path}: no UV set {uv_set!r} (the file has {have}; --uv-set takes 0 or 1 here, "
                             "names in FBX files)")
    return validate(mesh, what=what)


def _materials(path: str, names: dict, gltf_mats) -> tuple:
    """The Material of each name (in index order): from the glTF document, or the OBJ's MTL
    files (a name they do not define is a plain white material)."""
    from bakery.io.materials import Material, mtl_materials

    if gltf_mats is not None:
        by_name = {m.name: m for m in gltf_mats}
    elif path.lower().endswith(".obj"):
        by_name = mtl_materials(path)
    else:
        by_name = {}
    return tuple(by_name.get(n) or Material(name=n) for n in names)


def _read_plain(path: str, gltf: tuple | None):
    """[(part, transform)] of a plain binary PLY, OBJ or glTF read without trimesh (see
    readers.py), or None."""
    from bakery.io import readers

    try:
        if gltf is not None:
            return readers.read_gltf(*gltf)
        part = readers.read_plain(path)
        return None if part is None else [(part | {"tangents": None}, np.eye(4))]
    except (OSError, ValueError, IndexError, KeyError, TypeError, MemoryError):
        return None  # trimesh reads it, or says why it cannot


def _gltf_document(path: str) -> tuple[dict, bytes]:
    """The JSON document and binary chunk of a .glb (or a .gltf with its first buffer)."""
    import json
    import struct

    with open(path, "rb") as fh:
        data = fh.read()
    if path.lower().endswith(".glb"):
        jlen = struct.unpack_from("<I", data, 12)[0]
        doc = json.loads(data[20:20 + jlen])
        binary = b""
        if len(data) > 28 + jlen:
            blen = struct.unpack_from("<I", data, 20 + jlen)[0]
            binary = data[28 + jlen:28 + jlen + blen]
        return doc, binary
    doc = json.loads(data)
    binary = b""
    buffers = doc.get("buffers", [])
    if buffers and "uri" in buffers[0]:
        uri = buffers[0]["uri"]
        if uri.startswith("data:"):
            import base64

            binary = base64.b64decode(uri.split(",", 1)[1])
        elif os.path.isfile(os.path.join(os.path.dirname(path), uri)):
            with open(os.path.join(os.path.dirname(path), uri), "rb") as fh:
                binary = fh.read()
    return doc, binary


def _gltf_tangents(gltf: tuple) -> list[tuple[np.ndarray, np.ndarray]]:
    """(POSITION (n, 3) float32, TANGENT (n, 4) float64) of every glTF primitive that has TANGENT."""
    from bakery.io.readers import gltf_accessor

    doc, binary = gltf
    found = []
    for mesh in doc.get("meshes", []):
        for prim in mesh.get("primitives", []):
            attrs = prim.get("attributes", {})
            if "TANGENT" in attrs and "POSITION" in attrs:
                pos = gltf_accessor(doc, binary, attrs["POSITION"], "VEC3", float_only=True)
                tan = gltf_accessor(doc, binary, attrs["TANGENT"], "VEC4", float_only=True)
                if pos is not None and tan is not None:
                    found.append((pos, tan.astype(np.float64)))
    return found


def file_texture(path: str, slot: str = "baseColorTexture", *, gltf: tuple | None = None) -> Optional[np.ndarray]:
    """The first texture a mesh file names for a slot, as (H, W, 3) float32 (as stored: sRGB
    colour, or encoded normals), or None. slot: "baseColorTexture" (OBJ map_Kd) or
    "normalTexture" (OBJ norm / map_Bump). A named but unreadable texture is an InputError.
    gltf : the (document, binary) of a glTF file already read by _gltf_document."""
    keys = {"baseColorTexture": ("map_Kd",), "normalTexture": ("norm", "map_Bump", "bump")}[slot]
    import tempfile

    from bakery.io.imageio import read_image

    suffix = os.path.splitext(path)[1].lower()
    folder = os.path.dirname(os.path.abspath(path))
    image_path = None
    blob = None
    if suffix == ".obj":
        from bakery.io.materials import mtllibs

        for lib in mtllibs(path):
            mtl = os.path.join(folder, lib)
            if not os.path.isfile(mtl):
                continue
            with open(mtl, encoding="utf-8", errors="replace") as fh:
                for ln in fh:
                    parts = ln.split()
                    if parts and parts[0] in keys and len(parts) > 1:
                        image_path = os.path.join(os.path.dirname(mtl), parts[-1])
                        break
            if image_path:
                break
    elif suffix in (".glb", ".gltf"):
        doc, binary = gltf if gltf is not None else _gltf_document(path)
        for mat in doc.get("materials", []):
            tex = (mat.get("pbrMetallicRoughness", {}).get("baseColorTexture") if slot == "baseColorTexture"
                   else mat.get("normalTexture"))
            if tex is None:
                continue
            src = doc["textures"][tex["index"]].get("source")
            img = doc["images"][src]
            if "bufferView" in img:
                view = doc["bufferViews"][img["bufferView"]]
                off = view.get("byteOffset", 0)
                blob = binary[off:off + view["byteLength"]]
            elif img.get("uri", "").startswith("data:"):
                import base64

                blob = base64.b64decode(img["uri"].split(",", 1)[1])
            elif "uri" in img:
                image_path = os.path.join(folder, img["uri"])
            break
    if image_path is None and blob is None:
        return None
    if blob is not None:
        with tempfile.NamedTemporaryFile(suffix=".png" if blob[:4] == b"\x89PNG" else ".jpg") as tmp:
            tmp.write(blob)
            tmp.flush()
            img, _ = read_image(tmp.name)
    else:
        if not os.path.isfile(image_path):
            raise InputError(f"{path}: texture {image_path} not found")
        img, _ = read_image(image_path)
    if img.shape[2] == 1:
        img = np.repeat(img, 3, axis=2)
    return np.ascontiguousarray(img[:, :, :3])


def with_normals(mesh: Mesh) -> tuple[Mesh, int]:
    """The mesh with unit normals: its own when present, else angle-weighted smooth normals.

    Returns the mesh and the number of zero-length normals replaced by +Z.
    """
    if mesh.normals is not None:
        n, bad = _normalize_rows(mesh.normals)
        return dataclasses.replace(mesh, normals=n), bad
    return dataclasses.replace(mesh, normals=smooth_vertex_normals(mesh.vertices, mesh.faces, mesh.part)), 0


def save_ply(path: str | os.PathLike, mesh: Mesh) -> None:
    """Write a binary little-endian PLY with positions, normals (if any) and UVs (if any), atomically."""
    path = os.fspath(path)
    v = mesh.vertices.astype("<f4")
    cols = [v]
    props = ["property float x", "property float y", "property float z"]
    if mesh.normals is not None:
        cols.append(mesh.normals.astype("<f4"))
        props += ["property float nx", "property float ny", "property float nz"]
    if mesh.uv is not None:
        cols.append(mesh.uv.astype("<f4"))
        props += ["property float s", "property float t"]
    vert = np.ascontiguousarray(np.concatenate(cols, axis=1))
    faces = np.empty(len(mesh.faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    faces["n"] = 3
    faces["i"] = mesh.faces
    header = "\n".join(
        ["ply", "format binary_little_endian 1.0", f"element vertex {len(v)}", *props,
         f"element face {len(mesh.faces)}", "property list uchar int vertex_indices", "end_header"]
    ) + "\n"
    _atomic_write(path, [header.encode("ascii"), vert.tobytes(), faces.tobytes()])


def save_obj(path: str | os.PathLike, mesh: Mesh, *, mtllib: str | None = None, material: str | None = None) -> None:
    """Write an OBJ with v / vt / vn (as present; vertex colours as `v x y z r g b`), one index
    per vertex for all three, atomically. A mesh with named parts gets an `o` statement before
    each run of its faces in one part."""
    path = os.fspath(path)
    head = "# written by bakery\n"
    if mtllib:
        head += f"mtllib {mtllib}\n"
    if mesh.part is None:
        head += f"o {os.path.splitext(os.path.basename(path))[0]}\n"
    if material:
        head += f"usemtl {material}\n"
    parts = [head.encode()]

    def block(prefix: str, arr: np.ndarray) -> bytes:
        buf = io.BytesIO()
        np.savetxt(buf, arr, fmt=prefix + " " + " ".join(["%.9g"] * arr.shape[1]))
        return buf.getvalue()

    if mesh.colors is not None:  # the common `v x y z r g b` extension, colours in sRGB 0..1
        from bakery.bake.mips import linear_to_srgb

        parts.append(block("v", np.concatenate([mesh.vertices, linear_to_srgb(mesh.colors)], axis=1)))
    else:
        parts.append(block("v", mesh.vertices))
    if mesh.uv is not None:
        parts.append(block("vt", mesh.uv))
    if mesh.normals is not None:
        parts.append(block("vn", mesh.normals))
    f = mesh.faces + 1
    if mesh.uv is not None and mesh.normals is not None:
        fmt, cols = "f %d/%d/%d %d/%d/%d %d/%d/%d", np.repeat(f, 3, axis=1)
    elif mesh.uv is not None:
        fmt, cols = "f %d/%d %d/%d %d/%d", np.repeat(f, 2, axis=1)
    elif mesh.normals is not None:
        fmt, cols = "f %d//%d %d//%d %d//%d", np.repeat(f, 2, axis=1)
    else:
        fmt, cols = "f %d %d %d", f
    runs = [(0, len(cols), None)]
    if mesh.part is not None:
        cut = np.flatnonzero(np.diff(mesh.part)) + 1
        lo = np.concatenate([[0], cut])
        hi = np.concatenate([cut, [len(cols)]])
        runs = [(a, b, mesh.part_names[mesh.part[a]] or "unnamed") for a, b in zip(lo.tolist(), hi.tolist())]
    for a, b, name in runs:
        buf = io.BytesIO()
        if name is not None:
            buf.write(f"o {name}\n".encode())
        np.savetxt(buf, cols[a:b], fmt=fmt)
        parts.append(buf.getvalue())
    _atomic_write(path, parts)


def _atomic_write(path: str, chunks: list[bytes]) -> None:
    tmp = f"{path}.tmp-{os.getpid()}"
    try:
        with open(tmp, "wb") as fh:
            for c in chunks:
                fh.write(c)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
