"""Render a mesh with its maps: rasterize, interpolate, shade; AOVs; the compare sheet."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from bakery.bake.mips import MipKind, build_chain, linear_to_srgb, srgb_to_linear
from bakery.bake.sampling import MipAtlas, sample_nearest
from bakery.bake.texels import interpolate
from bakery.mesh import Mesh, face_normals, with_normals
from bakery.preview.camera import Camera
from bakery.preview.raster import rasterize, to_screen
from bakery.preview.shade import (
    Light,
    MappedTexture,
    Material,
    bump_normal,
    cube_lookup,
    decode_normal_map,
    lod_from_uv,
    phong,
    sky_cube,
)


@dataclasses.dataclass(frozen=True)
class Maps:
    """Maps to render with, as arrays (row 0 at the top).

    normal : (h, w, 3) tangent-space unit vectors (decoded, convention applied)
    bump : (h, w) heights in mesh units
    color : (h, w, 3) sRGB
    ao : (h, w) ambient occlusion, 1 = open: scales the ambient term
    light : (h, w) baked irradiance: replaces the lights' diffuse term
    """

    normal: np.ndarray | None = None
    bump: np.ndarray | None = None
    color: np.ndarray | None = None
    ao: np.ndarray | None = None
    light: np.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class RenderOptions:
    """width, height : pixels; supersample : K (renders at K x and box-filters down);
    filter : nearest, bilinear or trilinear; cull_backfaces; lit (False: colour only);
    env : None, "sky" or a list of six cube faces; lights : None for the default key light."""

    width: int = 1024
    height: int = 768
    supersample: int = 1
    filter: str = "trilinear"
    cull_backfaces: bool = False
    lit: bool = True
    env: object = None
    lights: tuple | None = None
    material: Material = Material()
    background: tuple = (0.05, 0.05, 0.06)


@dataclasses.dataclass
class Frame:
    """A rendered frame: image (H, W, 3) sRGB float32 and the AOVs at 1 sample per pixel:
    normal (H, W, 3) world shading normals, depth (H, W) distance from the eye, uv (H, W, 2),
    mip_level (H, W), mask (H, W) bool."""

    image: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    uv: np.ndarray
    mip_level: np.ndarray
    mask: np.ndarray


def default_lights(camera: Camera) -> tuple:
    """A key light above and to the right of the eye, irradiance 1 at the target."""
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (camera.eye, camera.target, camera.up))
    f = target - eye
    dist = np.linalg.norm(f)
    f /= dist
    r = np.cross(f, up)
    r /= max(np.linalg.norm(r), 1e-12)
    u = np.cross(r, f)
    pos = eye + (0.5 * r + 0.6 * u) * dist
    d2 = float(np.sum((pos - target) ** 2))
    return (Light(tuple(pos), intensity=d2),)


def _frames(mesh: Mesh):
    """Per-corner tangents and signs: the file's (glTF TANGENT) or MikkTSpace."""
    if mesh.tangents is not None:
        t = mesh.tangents[mesh.faces]
        return t[..., :3], np.where(t[..., 3] >= 0, 1.0, -1.0)
    from bakery.bake.tangents import mesh_tangents

    fr = mesh_tangents(mesh)
    return fr.tangent, fr.sign


@dataclasses.dataclass
class Prepared:
    """What does not change from frame to frame: the mesh with normals, its face normals, the
    tangent frames a normal map needs, each map's mip chain, the surface derivatives for bump."""

    mesh: Mesh
    face_normals: np.ndarray
    maps: Maps
    filter: str
    tangent: np.ndarray | None = None
    sign: np.ndarray | None = None
    corners: np.ndarray | None = None  # (F, 3, k) P | N | UV (| T | sign) (| RGB), interpolated in one pass
    color_col: int | None = None  # where the vertex colours start in `corners`, when they are used
    normal_tex: MappedTexture | None = None
    bump_tex: MappedTexture | None = None
    color_tex: MappedTexture | None = None
    ao_tex: MappedTexture | None = None
    light_tex: MappedTexture | None = None
    derivatives: tuple | None = None


def prepare(mesh: Mesh, maps: Maps = Maps(), filter: str = "trilinear") -> Prepared:
    """Per-scene work, done once for any number of frames."""
    mesh, _ = with_normals(mesh)
    fn, _ = face_normals(mesh.vertices, mesh.faces)
    p = Prepared(mesh=mesh, face_normals=fn, maps=maps, filter=filter)
    if mesh.uv is None:
        return p
    if maps.normal is not None:
        p.normal_tex = MappedTexture([lv.data for lv in build_chain(maps.normal, None, MipKind.NORMAL, padding=0)], filter)
        p.tangent, p.sign = _frames(mesh)
    if maps.bump is not None:
        h = maps.bump.astype(np.float64)[:, :, None]
        p.bump_tex = MappedTexture([lv.data for lv in build_chain(h, None, MipKind.HEIGHT, padding=0)], filter)
        p.derivatives = _surface_derivatives(mesh)
    for name in ("ao", "light"):  # scalars, averaged arithmetically
        img = getattr(maps, name)
        if img is not None:
            h = np.asarray(img, dtype=np.float64)[:, :, None]
            setattr(p, f"{name}_tex", MappedTexture([lv.data for lv in build_chain(h, None, MipKind.HEIGHT, padding=0)],
                                                    filter))
    if maps.color is not None:
        # linear light, averaged arithmetically
        lin = srgb_to_linear(maps.color)
        p.color_tex = MappedTexture([lv.data for lv in build_chain(lin, None, MipKind.HEIGHT, padding=0)], filter)
    return p


def _corners(p: Prepared) -> np.ndarray:
    """Every per-corner attribute side by side, so one interpolation serves them all."""
    if p.corners is None:
        m = p.mesh
        parts = [m.vertices[m.faces], m.normals[m.faces]]
        parts.append(m.uv[m.faces] if m.uv is not None else np.zeros((m.n_faces, 3, 2)))
        if p.tangent is not None:
            parts += [p.tangent, p.sign[:, :, None]]
        if p.color_tex is None and m.colors is not None:  # vertex colours (linear light), when no colour map
            p.color_col = sum(x.shape[2] for x in parts)
            parts.append(m.colors[m.faces])
        p.corners = np.ascontiguousarray(np.concatenate(parts, axis=2))
    return p.corners


def frustum(mesh: Mesh, camera: Camera, W: int, H: int) -> np.ndarray:
    """The camera's world-to-clip matrix for a W x H image, its near and far planes around the
    mesh (unless the camera sets them)."""
    lo, hi = mesh.bounds()
    eye = np.asarray(camera.eye, dtype=np.float64)
    radius = np.linalg.norm(hi - lo) / 2
    dist = np.linalg.norm((lo + hi) / 2 - eye)
    near = camera.near or max(1e-4 * (dist + radius), dist - radius * 1.5, 1e-6 * max(radius, 1e-30))
    far = camera.far or (dist + radius * 1.5)
    return camera.projection(W / H, near, far) @ camera.view()


def render(mesh: Mesh | Prepared, camera: Camera, maps: Maps = Maps(), options: RenderOptions = RenderOptions()) -> Frame:
    """Render one frame of a mesh (with normals; UVs when it has maps), or of a prepared scene."""
    prep = mesh if isinstance(mesh, Prepared) else prepare(mesh, maps, options.filter)
    mesh, maps = prep.mesh, prep.maps
    K = options.supersample
    W, H = options.width * K, options.height * K
    eye = np.asarray(camera.eye, dtype=np.float64)
    mvp = frustum(mesh, camera, W, H)
    if _compiled_shading(prep, options):
        screen = to_screen(mesh.vertices, mesh.faces, mvp, W, H, cull_backfaces=options.cull_backfaces)
        return _render_bands(prep, camera, options, screen, eye, H, W, K)
    frag = rasterize(mesh.vertices, mesh.faces, mvp, W, H, cull_backfaces=options.cull_backfaces)
    on = np.flatnonzero(frag.mask)
    f, b = frag.face[on], frag.bary[on]
    attrs = interpolate(_corners(prep), f, b)  # (n, 8 or 12): P, N, UV (, T, sign)
    P, Nraw = attrs[:, 0:3], attrs[:, 3:6]
    nl = np.linalg.norm(Nraw, axis=1)
    fn = prep.face_normals
    n = np.where((nl > 1e-12)[:, None], Nraw / np.where(nl > 1e-12, nl, 1.0)[:, None], fn[f])
    uv = attrs[:, 6:8]
    uv_img, lod_for, mip_level = _mip_levels(prep, uv, on, frag, H, W)
    if prep.normal_tex is not None:
        c = prep.normal_tex.sample(uv, lod_for(prep.normal_tex))
        Tp = attrs[:, 8:11]
        sp = np.where(attrs[:, 11] >= 0, 1.0, -1.0)
        n = decode_normal_map(c, Nraw, Tp, sp)
    if prep.bump_tex is not None:
        tex = prep.bump_tex
        lod = lod_for(tex)
        du = np.array([1.0 / tex.width, 0.0])
        dv = np.array([0.0, 1.0 / tex.height])
        hu = (tex.sample(uv + du, lod) - tex.sample(uv - du, lod))[:, 0] / (2 * du[0])
        hv = (tex.sample(uv + dv, lod) - tex.sample(uv - dv, lod))[:, 0] / (2 * dv[1])
        Pu, Pv = prep.derivatives
        n = bump_normal(n, Pu[f], Pv[f], hu, hv)
    if prep.color_tex is not None:
        color = prep.color_tex.sample(uv, lod_for(prep.color_tex))
    elif prep.color_col is not None:
        color = attrs[:, prep.color_col:prep.color_col + 3]
    else:
        color = np.tile(np.asarray(srgb_to_linear(np.array(options.material.albedo))), (len(on), 1))
    # two-sided: a triangle seen from behind is shaded on the side the viewer sees
    back = np.einsum("ij,ij->i", fn[f], eye[None, :] - P) < 0
    n = np.where(back[:, None], -n, n)
    if options.lit:
        lights = options.lights or default_lights(camera)
        scalar = {name: None if tex is None else tex.sample(uv, lod_for(tex))[:, 0]
                  for name, tex in (("ao", prep.ao_tex), ("light", prep.light_tex))}
        rgb = phong(P, n, eye, color, lights, options.material, ambient_scale=scalar["ao"], irradiance=scalar["light"])
        if options.env is not None and options.material.reflect > 0:
            faces = sky_cube() if options.env == "sky" else options.env
            v = eye[None, :] - P
            v /= np.linalg.norm(v, axis=1, keepdims=True)
            r = 2 * np.einsum("ij,ij->i", n, v)[:, None] * n - v
            rgb = rgb * (1 - options.material.reflect) + options.material.reflect * cube_lookup(faces, r)
    else:
        rgb = color
    return _finish(options, rgb, n, np.linalg.norm(P - eye, axis=1), on, uv_img, mip_level, frag, H, W, K)


def _mip_levels(prep: Prepared, uv: np.ndarray, on: np.ndarray, frag, H: int, W: int):
    """The fragments' UVs as an image (H*W, 2), a lookup of each fragment's mip level in a
    texture of a given size (computed once per size), and the mip-level AOV (the level in the
    first map there is, colour first; 0 without maps)."""
    uv_img = np.zeros((H * W, 2))
    uv_img[on] = uv
    face_img = frag.face.reshape(H, W)
    cache = {}

    def lod_for(tex: MappedTexture):
        key = (tex.height, tex.width)
        if key not in cache:
            cache[key] = lod_from_uv(uv_img.reshape(H, W, 2), face_img, tex.height, tex.width).reshape(-1)[on]
        return cache[key]

    ref = _aov_texture(prep)
    return uv_img, lod_for, (lod_for(ref) if ref is not None else np.zeros(len(on)))


def _aov_texture(prep: Prepared) -> MappedTexture | None:
    """The map whose mip level the mip-level AOV shows: the first there is, colour first."""
    return prep.color_tex or prep.normal_tex or prep.bump_tex or prep.ao_tex or prep.light_tex


def _compiled_shading(prep: Prepared, options: RenderOptions) -> bool:
    """Whether the frame can take the compiled path (render in bands, jit.shade): everything but
    reflections in cube faces other than float32 RGB images, which take the numpy passes."""
    from bakery.preview import jit

    _corners(prep)
    if not jit.enabled():
        return False
    if options.env is None or options.material.reflect <= 0 or options.env == "sky":
        return True
    return all(np.asarray(f).dtype == np.float32 and np.ndim(f) == 3 and np.shape(f)[2] == 3 for f in options.env)


BAND_SAMPLES = 1 << 19  # samples per band of the compiled path (its buffers are this size, reused)
LOD_MARGIN = 4  # rows of context a band's mip levels need on each side (lod_from_uv looks 3 away)


def _render_bands(prep, camera, options, screen, eye, H, W, K) -> Frame:
    """render() on the compiled path, in bands of sample rows: each band scanned (its rows in
    parallel), shaded in one compiled pass and filtered into the frame, with buffers of one
    band's size reused, so a 4x4-supersampled frame never holds all its samples. Every step
    is the numpy path's arithmetic (tested to give the same frames): a band's mip levels see
    LOD_MARGIN rows beyond it, all that lod_from_uv's differences and fills reach; and a map
    (colour, bump, AO, light) is shaded in float64 in every band once any band's lookups in it mix two
    mip levels, as one lookup of the whole frame would (the bands shaded before with it in
    float32 are shaded again)."""
    from bakery.preview import jit

    h, w = options.height, options.width
    rows = max(K, BAND_SAMPLES // max(W, 1) // K * K)
    area, jmin, jmax, imin, imax = jit.tri_boxes(screen.pix, H, W)
    drawable = np.flatnonzero(screen.usable & (jmax >= jmin) & (imax >= imin) & (np.abs(area) > 0))
    d_lo, d_hi = imin[drawable], imax[drawable]
    n_buf = min(H, rows + 2 * LOD_MARGIN) * W
    buf = (np.empty(n_buf, np.int64), np.empty(n_buf), np.empty((n_buf, 3)), np.empty((n_buf, 2)))
    out = Frame(image=np.empty((h, w, 3), np.float32), normal=np.empty((h, w, 3), np.float32),
                depth=np.empty((h, w), np.float32), uv=np.empty((h, w, 2), np.float32),
                mip_level=np.empty((h, w), np.float32), mask=np.empty((h, w), bool))
    lights = (options.lights or default_lights(camera)) if options.lit else ()
    shading = dict(pos=np.array([lt.position for lt in lights], dtype=np.float64).reshape(-1, 3),
                   inten=np.array([lt.intensity for lt in lights], dtype=np.float64),
                   bg=np.asarray(srgb_to_linear(np.asarray(options.background, dtype=np.float64)), np.float64),
                   albedo=np.asarray(srgb_to_linear(np.array(options.material.albedo)), np.float64),
                   deriv=(np.ascontiguousarray(np.stack(prep.derivatives, axis=1)) if prep.derivatives is not None
                          else np.zeros((1, 2, 3))))
    reflect = options.env is not None and options.material.reflect > 0 and options.lit
    faces = (sky_cube() if options.env == "sky" else options.env) if reflect else [np.zeros((1, 1, 3), np.float32)]
    cube = MipAtlas(faces)  # the six faces stored flat, as a chain's levels are
    shading["env"] = cube.flat
    shading["env_dims"] = np.ascontiguousarray(np.stack([cube.h, cube.w, cube.offset], axis=1))
    shading["reflect"] = float(options.material.reflect) if reflect else 0.0
    mixed = set()  # the maps whose lookups mixed two mip levels in some band: float64 from then on
    band = functools.partial(_render_band, prep, options, screen, (area, jmin, jmax, imin, imax), drawable, d_lo,
                             d_hi, buf, out, shading, mixed, eye, H=H, W=W, K=K)
    shaded32 = [((r0, min(H, r0 + rows)), band(r0, min(H, r0 + rows))) for r0 in range(0, H, rows)]
    for (r0, r1), as32 in shaded32:  # (band, the maps it shaded in float32)
        if as32 & mixed:
            band(r0, r1)
    return out


def _render_band(prep, options, screen, boxes, drawable, d_lo, d_hi, buf, out, shading, mixed, eye, r0, r1, *, H, W,
                 K):
    """Sample rows r0..r1-1 of the frame into `out` (its pixel rows r0 / K .. r1 / K). Adds to
    `mixed` the maps whose lookups here mixed mip levels; returns the set of maps it shaded in
    float32 (see _render_bands)."""
    from bakery.preview import jit

    area, jmin, jmax, imin, imax = boxes
    a0, a1 = max(0, r0 - LOD_MARGIN), min(H, r1 + LOD_MARGIN)
    sel = drawable[(d_hi >= a0) & (d_lo <= a1 - 1)]
    n = (a1 - a0) * W
    face, depth, bary, uv_win = (x[:n] for x in buf)
    jit.scan_rows(screen.pix, area, jmin, jmax, imin, imax, sel, screen.z, screen.w, screen.pbary,
                  screen.n_whole, screen.parent,
                  a0, a1, W, face, depth, bary, prep.corners, uv_win, jit.threads())
    s0, s1 = (r0 - a0) * W, (r1 - a0) * W
    face_in = face[s0:s1]
    on, f, b, uv = jit.compact(face, bary, uv_win, s0, s1)
    cache = {}

    def lod_for(tex: MappedTexture):
        key = (tex.height, tex.width)
        if key not in cache:
            cache[key] = jit.lod_at(uv_win, face, a1 - a0, W, tex.height, tex.width, s0, on, jit.threads())
        return cache[key]

    ref = _aov_texture(prep)
    mip_level = lod_for(ref) if ref is not None else np.zeros(len(on))
    as32 = set()

    def lookup(tex, name=None, at=None):
        """The samples (at the fragments' UVs, or at `at`) as float64; a named map (colour, bump,
        AO, light) is also noted as float32 (shaded so while no band mixed its levels) or as
        mixed (sample's dtype: float64)."""
        at = uv if at is None else at
        if tex.mode == "trilinear" and len(on):
            values, mix = tex.sample64(at, lod_for(tex))
        else:
            values = tex.sample(at, lod_for(tex))
            values, mix = values.astype(np.float64), values.dtype != np.float32
        if name is not None and len(on):
            if mix:
                mixed.add(name)
            if name not in mixed:
                as32.add(name)
        return values

    has_n = prep.normal_tex is not None
    c = lookup(prep.normal_tex) if has_n else np.zeros((1, 3))
    if prep.color_tex is not None:
        color = lookup(prep.color_tex, "color")
    elif prep.color_col is not None:  # vertex colours: interpolated in the shading pass
        color = np.zeros((1, 3))
    else:
        color = np.ascontiguousarray(np.broadcast_to(shading["albedo"], (len(on), 3)))
    scal = np.zeros((len(on), 4))
    for k, (name, tex) in enumerate((("ao", prep.ao_tex), ("light", prep.light_tex))):
        if tex is not None and options.lit:
            scal[:, k] = lookup(tex, name)[:, 0]
    if prep.bump_tex is not None:  # render's central differences of the heights, in numpy's dtypes
        tex = prep.bump_tex
        for k, step in ((2, np.array([1.0 / tex.width, 0.0])), (3, np.array([0.0, 1.0 / tex.height]))):
            ahead, behind = lookup(tex, "bump" if k == 2 else None, uv + step), lookup(tex, None, uv - step)
            diff = ahead - behind if "bump" in mixed else (ahead.astype(np.float32) - behind.astype(np.float32))
            scal[:, k] = diff[:, 0] / (2 * step[k - 2])
    sflags = np.array([prep.ao_tex is not None, "ao" in as32, prep.light_tex is not None, "light" in as32,
                       -1 if prep.color_col is None else prep.color_col, prep.bump_tex is not None,
                       shading["reflect"] > 0], np.int64)
    m = options.material
    args = (prep.corners, f, b, has_n, c, color, "color" in as32, eye, shading["pos"], shading["inten"],
            float(m.ambient), float(m.diffuse), float(m.specular), float(m.shininess), prep.face_normals,
            bool(options.lit), scal, shading["deriv"], shading["env"], shading["env_dims"], shading["reflect"], sflags)
    mip_level = np.ascontiguousarray(mip_level, dtype=np.float64)
    p0, p1 = r0 // K, r1 // K
    w = W // K
    if K == 1:  # shaded straight into the frame
        jit.shade_frame1(*args, on, mip_level, shading["bg"], out.image[p0:p1].reshape(-1, 3),
                         out.normal[p0:p1].reshape(-1, 3), out.depth[p0:p1].reshape(-1),
                         out.mip_level[p0:p1].reshape(-1))
        out.uv[p0:p1] = uv_win[s0:s1].reshape(p1 - p0, w, 2)
        out.mask[p0:p1] = (face_in >= 0).reshape(p1 - p0, w)
    else:  # K x K samples box filtered into the frame's pixels
        rgb, nrm, dep = jit.shade(*args)
        image, normal, depth_img, mip_img, pick = jit.frame_k(rgb, nrm, dep, mip_level, on, shading["bg"],
                                                              r1 - r0, W, K)
        out.image[p0:p1], out.normal[p0:p1], out.depth[p0:p1], out.mip_level[p0:p1] = (image, normal, depth_img,
                                                                                      mip_img)
        out.uv[p0:p1] = uv_win[s0:s1][pick].reshape(p1 - p0, w, 2)
        out.mask[p0:p1] = (face_in[pick] >= 0).reshape(p1 - p0, w)
    return as32


def _finish(options, rgb, n, depth, on, uv_img, mip_level, frag, H, W, K) -> Frame:
    """The frame from the shaded samples (the numpy path): background, K x K box filter in
    linear light, sRGB, and the AOVs at the centre sample of each pixel."""
    img = np.empty((H * W, 3))
    img[:] = srgb_to_linear(np.asarray(options.background))
    img[on] = rgb
    img = img.reshape(H, W, 3)
    if K > 1:  # supersampling: box filter in linear light
        img = img.reshape(options.height, K, options.width, K, 3).mean(axis=(1, 3))
    image = linear_to_srgb(img).astype(np.float32)
    # AOVs at one sample per pixel: the centre sample of each K x K block
    pick = _centre_samples(options.height, options.width, K)
    normal_a = np.zeros((H * W, 3))
    normal_a[on] = n
    depth_a = np.zeros(H * W)
    depth_a[on] = depth
    mip_a = np.zeros(H * W)
    mip_a[on] = mip_level
    mask = frag.mask
    return Frame(
        image=image,
        normal=normal_a[pick].reshape(options.height, options.width, 3).astype(np.float32),
        depth=depth_a[pick].reshape(options.height, options.width).astype(np.float32),
        uv=uv_img[pick].reshape(options.height, options.width, 2).astype(np.float32),
        mip_level=mip_a[pick].reshape(options.height, options.width).astype(np.float32),
        mask=mask[pick].reshape(options.height, options.width),
    )


def _centre_samples(h: int, w: int, K: int) -> np.ndarray:
    """Flat indices, in the K x supersampled image, of the sample at (or next to) each pixel's centre."""
    i = np.arange(h) * K + K // 2
    j = np.arange(w) * K + K // 2
    return (i[:, None] * (w * K) + j[None, :]).reshape(-1)


def _surface_derivatives(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """dP/du and dP/dv per triangle (F, 3) each, from its positions and UVs."""
    tri = mesh.vertices[mesh.faces]
    t = mesh.uv[mesh.faces]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    d1, d2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    det = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    det = np.where(np.abs(det) > 1e-300, det, 1.0)
    Pu = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) / det[:, None]
    Pv = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) / det[:, None]
    return Pu, Pv


def angle_stats(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> dict:
    """Angle statistics (degrees) between unit normals a and b (H, W, 3) where mask."""
    x = a[mask].astype(np.float64)
    y = b[mask].astype(np.float64)
    x /= np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-300)
    y /= np.maximum(np.linalg.norm(y, axis=1, keepdims=True), 1e-300)
    ang = np.degrees(np.arctan2(np.linalg.norm(np.cross(x, y), axis=1), np.einsum("ij,ij->i", x, y)))
    if ang.size == 0:
        return {"angle_deg": {"mean": 0.0, "median": 0.0, "p95": 0.0, "p99": 0.0, "max": 0.0}, "pixels": 0}
    return {"angle_deg": {"mean": float(ang.mean()), "median": float(np.median(ang)),
                          "p95": float(np.percentile(ang, 95)), "p99": float(np.percentile(ang, 99)),
                          "max": float(ang.max())}, "pixels": int(ang.size)}


def heat(angle: np.ndarray, scale: float) -> np.ndarray:
    """A heat ramp (sRGB) for angles in degrees: black 0, red at scale / 2, yellow-white at scale."""
    t = np.clip(angle / scale, 0, 1)[..., None]
    c0, c1, c2 = np.array([0.0, 0.0, 0.0]), np.array([0.85, 0.1, 0.05]), np.array([1.0, 0.95, 0.6])
    return np.where(t < 0.5, c0 + (c1 - c0) * (t / 0.5), c1 + (c2 - c1) * ((t - 0.5) / 0.5)).astype(np.float32)


MISS_MARK = np.array([1.0, 0.0, 1.0], np.float32)  # magenta: no ramp colour of the heat map


def compare_sheet(high: Mesh, low: Mesh, maps: Maps, camera: Camera, options: RenderOptions,
                  misses: np.ndarray | None = None, mapped: Mesh | None = None) -> tuple[np.ndarray, dict]:
    """Four panels from one camera: high, low without maps, low with its maps, and a heat map of
    the angle between the high's and the mapped low's shading normals. Returns (image
    (2H, 2W, 3) sRGB, stats for the baked maps and, under "flat", for a flat map).

    misses : (h, w) bool texels of the maps that were filled because no ray hit there; pixels of
    the mapped low that show them are marked magenta in both lower panels (stats: miss_pixels).
    mapped : the mesh of the mapped panel when it is not the low itself (the low displaced by its
    height map: the silhouettes then agree, and the error is the map's own, not parallax).
    """
    jobs = [(high, Maps()), (low, Maps(color=maps.color)), (low if mapped is None else mapped, maps)]

    def frame(job):
        return render(prepare(job[0], job[1], options.filter), camera, options=options)

    from bakery.preview import jit

    if jit.enabled():  # the compiled loops use every core already
        fh, ff, fm = (frame(j) for j in jobs)
    else:  # the numpy passes release the GIL in their large operations: the three frames at once
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(3) as pool:
            fh, ff, fm = pool.map(frame, jobs)
    both = fh.mask & fm.mask
    stats = angle_stats(fh.normal, fm.normal, both)
    stats["flat"] = angle_stats(fh.normal, ff.normal, fh.mask & ff.mask)
    x = fh.normal.astype(np.float64)
    y = fm.normal.astype(np.float64)
    ang = np.degrees(np.arctan2(np.linalg.norm(np.cross(x, y), axis=2), np.sum(x * y, axis=2)))
    scale = max(5.0, float(np.ceil(stats["flat"]["angle_deg"]["p99"])))
    stats["heat_scale_deg"] = scale
    hm = np.where(both[..., None], heat(ang, scale), np.asarray(options.background, np.float32))
    mapped_img = fm.image
    if misses is not None:
        # the texel each pixel shows, as the renderer's nearest lookup finds it
        shown = sample_nearest(misses[:, :, None].astype(np.float32), fm.uv.reshape(-1, 2)).reshape(fm.mask.shape)
        marked = fm.mask & (shown > 0.5)
        stats["miss_pixels"] = int(marked.sum())
        mapped_img = np.where(marked[..., None], MISS_MARK, mapped_img)
        hm = np.where(marked[..., None], MISS_MARK, hm)
    titles = TITLES if mapped is None else TITLES_DISPLACED
    return labelled_sheet([fh.image, ff.image, mapped_img, hm], stats, options.background, titles), stats


TITLES = ("high", "low, no maps", "low with its maps", "normal error, high vs low with maps")
TITLES_DISPLACED = ("high", "low, no maps", "low displaced, with its maps", "normal error, high vs displaced low")


def _text(buf, x: int, y: int, text: str, size: int, color=(1.0, 1.0, 1.0)) -> None:
    """Draw text with OpenImageIO's built-in font, baseline at y."""
    import OpenImageIO as oiio

    oiio.ImageBufAlgo.render_text(buf, int(x), int(y), text, int(size), "", tuple(float(c) for c in color))


def labelled_sheet(panels: list, stats: dict, background, titles=TITLES) -> np.ndarray:
    """The compare sheet a user can read: the four panels (2 x 2) each under its title, and under
    the heat map a colour bar in degrees with the mean and p95 of the error (and of a flat map),
    and the miss marks' count when there are any. panels : four (H, W, 3) sRGB images."""
    import OpenImageIO as oiio

    H, W = panels[0].shape[:2]
    size = int(np.clip(H // 18, 11, 28))  # text height, pixels
    bar_h = max(6, size // 2)
    strip = size + size // 2  # above each panel: its title
    foot = 2 * strip + bar_h + size  # under the sheet: bar, ticks, statistics
    out = np.empty((2 * (H + strip) + foot, 2 * W, 3), np.float32)
    out[:] = np.asarray(background, np.float32) * 0.6
    for k, img in enumerate(panels):
        r, c = divmod(k, 2)
        y0 = r * (H + strip) + strip
        out[y0:y0 + H, c * W:(c + 1) * W] = img
    scale = stats["heat_scale_deg"]
    # the colour bar under the heat map, 0 .. scale degrees
    y_bar = 2 * (H + strip) + size // 2
    x0, x1 = W + size, 2 * W - size
    ramp = heat(np.linspace(0.0, scale, max(1, x1 - x0)), scale)
    out[y_bar:y_bar + bar_h, x0:x1] = ramp[None]
    buf = oiio.ImageBuf(np.ascontiguousarray(out))
    for k in range(4):
        r, c = divmod(k, 2)
        _text(buf, c * W + size // 2, r * (H + strip) + size, titles[k], size)
    for frac in (0.0, 0.5, 1.0):
        label = f"{scale * frac:g}" + (" deg" if frac == 1.0 else "")
        x = x0 + frac * (x1 - x0) - (len(label) * size * 0.5 if frac == 1.0 else len(label) * size * 0.25 * frac * 2)
        _text(buf, max(W, x), y_bar + bar_h + size, label, size * 0.8)
    a, f = stats["angle_deg"], stats["flat"]["angle_deg"]
    line = f"error mean {a['mean']:.2f} deg, p95 {a['p95']:.2f} deg (flat map: mean {f['mean']:.2f}, p95 {f['p95']:.2f})"
    _text(buf, size // 2, y_bar + bar_h + 2 * size + size // 2, line, size * 0.85)
    if stats.get("miss_pixels"):
        _text(buf, size // 2, y_bar + bar_h + size, f"magenta: {stats['miss_pixels']} pixels show texels no ray hit",
              size * 0.8, MISS_MARK)
    return np.clip(buf.get_pixels(oiio.FLOAT).reshape(out.shape), 0.0, 1.0)

