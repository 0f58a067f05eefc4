"""Shading for the preview: texture lookups with a mip level per pixel, normal maps decoded with
the per-pixel MikkTSpace frame, bump maps (Blinn), Phong lighting, cube-map reflections."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from bakery.bake.sampling import MipAtlas, sample_bilinear, sample_nearest, sample_trilinear
from bakery.preview.cube import FACES as _FACES


@dataclasses.dataclass(frozen=True)
class Light:
    """A point light: position (3,) world, intensity (irradiance 1 at distance 1 is 1)."""

    position: tuple
    intensity: float = 1.0


@dataclasses.dataclass(frozen=True)
class Material:
    """Phong: I = Ia ka C + sum_j Ij / s_j^2 [kd C (n.l) + ks (v.r)^shininess] (C: colour map or albedo)."""

    ambient: float = 0.15
    diffuse: float = 0.85
    specular: float = 0.25
    shininess: float = 32.0
    albedo: tuple = (0.8, 0.8, 0.8)
    reflect: float = 0.0  # weight of the environment reflection


class MappedTexture:
    """A map and its mip chain, sampled nearest, bilinear or trilinear (levels from the UV footprint)."""

    def __init__(self, levels: list[np.ndarray], mode: str = "trilinear"):
        self.levels = [np.asarray(lv, dtype=np.float32) for lv in levels]
        self.mode = mode
        self.height, self.width = self.levels[0].shape[:2]
        self.atlas = MipAtlas(self.levels) if mode == "trilinear" else None

    def sample(self, uv: np.ndarray, lod: np.ndarray) -> np.ndarray:
        if self.mode == "nearest":
            return sample_nearest(self.levels[0], uv)
        if self.mode == "bilinear":
            return sample_bilinear(self.levels[0], uv)
        return sample_trilinear(self.atlas, uv, lod)

    def sample64(self, uv: np.ndarray, lod: np.ndarray) -> tuple[np.ndarray, bool]:
        """The trilinear lookups compiled, as float64 (exact float32 values where one level is
        read), and whether any lookup mixed two levels (sample gives float64 then, else float32)."""
        from bakery.preview import jit

        at = self.atlas
        lod64 = np.ascontiguousarray(lod, dtype=np.float64)
        mixed = at.n > 1 and bool((lod64 > 0).any())  # (clip(lod, 0, n - 1) > 0).any()
        return jit.trilinear(at.flat, at.h, at.w, at.offset, at.n, np.ascontiguousarray(uv, dtype=np.float64),
                             lod64, mixed), mixed


def lod_from_uv(uv_img: np.ndarray, face_img: np.ndarray, tex_h: int, tex_w: int) -> np.ndarray:
    """Mip level per pixel: d = log2(texels per pixel), from screen-space UV differences.

    uv_img : (H, W, 2) UVs (any value where empty); face_img : (H, W) triangle or -1.
    Differences are taken to a neighbour on the same triangle (forward, else backward), in each
    direction that has one. A pixel with no such neighbour (a triangle a pixel wide) takes the
    smallest footprint of its neighbours that have one: a difference to another triangle may
    cross a UV seam, where the UVs jump across the atlas. Where none is known at all, level 0.
    """
    scale = np.array([tex_w, tex_h], dtype=np.float64)
    drawn = face_img >= 0

    def along(uv, f, d):
        """Texel-space length of the UV step to the next pixel along axis 1 (rows as given),
        and where it is known (a neighbour on the same triangle)."""
        n = f.shape[1]
        out = np.zeros(uv.shape[:2])
        have = np.zeros(uv.shape[:2], bool)
        if n < 2:
            return out, have
        fwd = np.linalg.norm((uv[:, 1:] - uv[:, :-1]) * scale, axis=-1)  # pixel j -> j+1, (H, n-1)
        same = (f[:, 1:] == f[:, :-1]) & d[:, 1:] & d[:, :-1]
        # forward for j < n-1, else backward for j > 0
        out[:, :-1] = np.where(same, fwd, 0.0)
        have[:, :-1] = same
        back = np.zeros_like(have)
        back[:, 1:] = same & ~have[:, 1:]
        out[:, 1:] = np.where(back[:, 1:], fwd, out[:, 1:])
        return out, have | back

    sx, kx = along(uv_img, face_img, drawn)
    sy, ky = along(uv_img.transpose(1, 0, 2), face_img.T, drawn.T)
    sy, ky = sy.T, ky.T
    rho = np.where(kx & ky, np.maximum(sx, sy), np.where(kx, sx, sy)).reshape(-1)
    known = (kx | ky).reshape(-1)
    H, W = face_img.shape
    missing = np.flatnonzero(drawn.reshape(-1) & ~known)  # usually a few pixels: work on them only
    for _ in range(2):  # spread from the neighbours, twice
        if not missing.size:
            break
        i, j = np.divmod(missing, W)
        cand = np.full(len(missing), np.inf)
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            ii, jj = i + di, j + dj
            inside = (ii >= 0) & (ii < H) & (jj >= 0) & (jj < W)
            idx = np.where(inside, ii * W + jj, 0)
            cand = np.minimum(cand, np.where(inside & known[idx], rho[idx], np.inf))
        fill = np.isfinite(cand)
        rho[missing[fill]] = cand[fill]
        known[missing[fill]] = True
        missing = missing[~fill]
    lod = np.log2(np.maximum(np.where(known, rho, 1.0), 1.0)).reshape(H, W)
    return np.where(drawn, lod, 0.0)


def decode_normal_map(c: np.ndarray, N: np.ndarray, T: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """n = normalize(c.x T + c.y B + c.z N), B = sign cross(N, T), N and T interpolated, unnormalized."""
    from bakery.bake.encode import decode

    return decode(c, N, T, sign)


def bump_normal(n: np.ndarray, Pu: np.ndarray, Pv: np.ndarray, hu: np.ndarray, hv: np.ndarray) -> np.ndarray:
    """Blinn's perturbed normal: n' ~ n + (hu (n x Pv) + hv (Pu x n)) / |Pu x Pv|.

    n (k, 3) unit; Pu, Pv (k, 3) surface derivatives dP/du, dP/dv; hu, hv (k,) height
    derivatives in mesh units per UV unit."""
    area = np.linalg.norm(np.cross(Pu, Pv), axis=1)
    area = np.where(area > 0, area, 1.0)
    p = n + (hu[:, None] * np.cross(n, Pv) + hv[:, None] * np.cross(Pu, n)) / area[:, None]
    return p / np.linalg.norm(p, axis=1, keepdims=True)


def phong(P, n, eye, color, lights, mat: Material, *, ambient_scale: np.ndarray | None = None,
          irradiance: np.ndarray | None = None) -> np.ndarray:
    """Linear RGB (k, 3) of Phong lighting with distance attenuation (n already faces the viewer's side).

    ambient_scale : (k,) multiplies the ambient term (an ambient-occlusion map).
    irradiance : (k,) replaces the lights' diffuse term sum Ij / s^2 (n.l) (a baked light map);
    their specular term stays.
    """
    v = eye[None, :] - P
    v /= np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)
    out = mat.ambient * color * (1.0 if ambient_scale is None else ambient_scale[:, None])
    if irradiance is not None:
        out = out + mat.diffuse * color * irradiance[:, None]
    for light in lights:
        L = np.asarray(light.position, dtype=np.float64)[None, :] - P
        s2 = np.maximum(np.einsum("ij,ij->i", L, L), 1e-300)
        L /= np.sqrt(s2)[:, None]
        ndl = np.maximum(np.einsum("ij,ij->i", n, L), 0.0)
        r = 2 * ndl[:, None] * n - L
        spec = np.where(ndl > 0, np.maximum(np.einsum("ij,ij->i", v, r), 0.0) ** mat.shininess, 0.0)
        diffuse = 0.0 if irradiance is not None else mat.diffuse * color * ndl[:, None]
        out = out + (light.intensity / s2)[:, None] * (diffuse + mat.specular * spec[:, None])
    return out


# -- environment ---------------------------------------------------------------------------



def cube_lookup(faces: list[np.ndarray], d: np.ndarray) -> np.ndarray:
    """Colour of directions d (k, 3) from a cube map (6 images, OpenGL face order and layout).

    The face is the one of d's largest component; the other two components, divided by it,
    locate the texel (the lecture's construction)."""
    ad = np.abs(d)
    major = np.argmax(ad, axis=1)
    positive = d[np.arange(len(d)), major] > 0
    face = major * 2 + (~positive)
    out = np.zeros((len(d), faces[0].shape[2]))
    for f, (ax, sgn, (sa, ss), (ta, ts)) in enumerate(_FACES):
        sel = face == f
        if not sel.any():
            continue
        m = ad[sel, ax]
        sc = ss * d[sel, sa] / m
        tc = ts * d[sel, ta] / m
        # s right, t down the face image; as UV with v up: (s, 1 - t)
        uv = np.stack([(sc + 1) / 2, 1 - (tc + 1) / 2], axis=1)
        img = faces[f]
        h, w = img.shape[:2]
        # clamp rather than wrap at the face's edges
        uv = np.clip(uv, 0.5 / w, 1 - 0.5 / w)
        out[sel] = sample_bilinear(img, uv)
    return out


def sky(d: np.ndarray, up_axis: int = 1) -> np.ndarray:
    """A procedural sky, linear RGB: blue gradient above, a dark sharp horizon line, ground below."""
    y = d[:, up_axis] / np.linalg.norm(d, axis=1)
    zenith, horizon, ground = np.array([0.10, 0.25, 0.65]), np.array([0.75, 0.85, 0.95]), np.array([0.20, 0.16, 0.12])
    t = np.clip(y, 0, 1)[:, None] ** 0.5
    c = np.where((y >= 0)[:, None], horizon * (1 - t) + zenith * t, ground * (0.6 + 0.4 * np.clip(-y, 0, 1))[:, None])
    line = np.abs(y) < 0.01
    c[line] = 0.02
    return c


@functools.lru_cache(maxsize=4)
def sky_cube(size: int = 256, up_axis: int = 1) -> tuple[np.ndarray, ...]:
    """The procedural sky as six cube faces (size x size), so it is looked up like any cube map.
    Made once per size (a turntable's frames share it): read-only arrays."""
    s = (np.arange(size) + 0.5) / size * 2 - 1
    S, Tt = np.meshgrid(s, s)  # S right, T down
    faces = []
    for ax, sgn, (sa, ss), (ta, ts) in _FACES:
        d = np.zeros((size, size, 3))
        d[..., ax] = sgn
        d[..., sa] = ss * S
        d[..., ta] = ts * Tt
        face = sky(d.reshape(-1, 3), up_axis).reshape(size, size, 3).astype(np.float32)
        face.flags.writeable = False
        faces.append(face)
    return tuple(faces)
