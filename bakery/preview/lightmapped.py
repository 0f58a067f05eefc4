"""A light-mapped scene rendered as an engine shows it: every pixel's diffuse radiance is its
material's base colour (factor x texture, TEXCOORD_0) times the light map's irradiance E
(TEXCOORD_1, trilinear) over pi, plus the material's emission; then an exposure and sRGB.
"""

from __future__ import annotations

import numpy as np

from bakery.bake.mips import MipKind, build_chain, linear_to_srgb
from bakery.bake.texels import interpolate
from bakery.errors import InputError
from bakery.mesh import Mesh, face_normals
from bakery.preview.camera import Camera
from bakery.preview.raster import rasterize
from bakery.preview.shade import MappedTexture, lod_from_uv


def render_lightmapped(mesh: Mesh, E: np.ndarray, camera: Camera, *, width: int, height: int, supersample: int = 1,
                       exposure: float | None = None, filter: str = "trilinear") -> tuple[np.ndarray, dict]:
    """(height, width, 3) sRGB image in 0..1 and what was shown (the exposure in stops, applied
    to the radiance; None: the one that puts the 90th percentile of the lit pixels at 0.8)."""
    if mesh.uv1 is None:
        raise InputError(f"{mesh.name or 'the scene'}: has no light-map UVs (TEXCOORD_1): give the scene.glb "
                         "bakery lightmap wrote")
    K = supersample
    W, H = width * K, height * K
    from bakery.preview.render import frustum

    eye = np.asarray(camera.eye, dtype=np.float64)
    mvp = frustum(mesh, camera, W, H)
    frag = rasterize(mesh.vertices, mesh.faces, mvp, W, H)
    on = np.flatnonzero(frag.mask)
    f, b = frag.face[on], frag.bary[on]
    uv1 = interpolate(mesh.uv1[mesh.faces], f, b)
    tex = MappedTexture([lv.data for lv in build_chain(np.asarray(E, np.float64)[:, :, :3], None, MipKind.HEIGHT,
                                                       padding=0)], filter)
    uv_img = np.zeros((H * W, 2))
    uv_img[on] = uv1
    lod = lod_from_uv(uv_img.reshape(H, W, 2), frag.face.reshape(H, W), tex.height, tex.width).reshape(-1)[on]
    irradiance = np.maximum(tex.sample(uv1, lod), 0.0)
    albedo = np.ones((len(on), 3))
    emission = np.zeros((len(on), 3))
    if mesh.material is not None and mesh.materials:
        uv0 = interpolate(mesh.uv[mesh.faces], f, b) if mesh.uv is not None else np.zeros((len(on), 2))
        mat = mesh.material[f]
        for m in np.unique(mat):
            if m < 0:
                continue
            sel = np.flatnonzero(mat == m)
            albedo[sel] = mesh.materials[m].sample("color", uv0[sel])
            if any(mesh.materials[m].emissive):
                emission[sel] = mesh.materials[m].sample("emissive", uv0[sel])
    # the side of a single-sided surface that is not the surface is black (no light reaches it)
    fn, _ = face_normals(mesh.vertices, mesh.faces)
    P = interpolate(mesh.vertices[mesh.faces], f, b)
    seen_back = np.einsum("ij,ij->i", fn[f], eye[None, :] - P) < 0
    if mesh.material is not None and mesh.materials:
        ds = np.array([m.double_sided for m in mesh.materials] + [False])[mesh.material[f]]
        seen_back &= ~ds
    radiance = albedo * irradiance / np.pi + emission
    radiance[seen_back] = 0.0
    if exposure is None:
        lum = radiance @ np.array([0.2126, 0.7152, 0.0722])
        lit = lum[lum > 0]
        ref = float(np.percentile(lit, 90)) if len(lit) else 1.0
        exposure = float(np.log2(0.8 / ref)) if ref > 0 else 0.0
    img = np.zeros((H * W, 3))
    img[on] = radiance * 2.0 ** exposure
    img = img.reshape(H, W, 3)
    if K > 1:
        img = img.reshape(height, K, width, K, 3).mean(axis=(1, 3))
    out = linear_to_srgb(np.clip(img, 0.0, 1.0)).astype(np.float32)
    return out, {"exposure_stops": exposure, "pixels": int(len(on) // (K * K))}
