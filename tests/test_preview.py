"""The preview rasterizer with known answers, and the Khronos tangent-space test models."""

import dataclasses
import json
import os

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import DATA
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from bakery.conventions import Convention, decode_normal
from bakery.io.imageio import read_image
from bakery.mesh import Mesh, file_texture, load_mesh, save_obj, weld_positions
from bakery.preview.camera import Camera
from bakery.preview.raster import rasterize
from bakery.preview.render import Maps, RenderOptions, render
from bakery.preview.shade import Material
from cli.main import cli


def quad(z0=0.0, z1=0.0, size=1.0, uv=True):
    v = np.array([[-size, -size, z0], [size, -size, z0], [size, size, z1], [-size, size, z1]], float)
    return Mesh(vertices=v, faces=np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0.0, 0, 1], (4, 1)),
                uv=np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) if uv else None)


def pixel_ray(cam, W, H, px, py):
    """World ray (origin, unit direction) through pixel centres (px, py)."""
    V = cam.view()
    t = np.tan(np.radians(cam.fov) / 2)
    x = ((px + 0.5) / W * 2 - 1) * t * W / H
    y = (1 - (py + 0.5) / H * 2) * t
    d_cam = np.stack([x, y, -np.ones_like(x)], -1)
    R = V[:3, :3]
    d = d_cam @ R  # camera -> world (R orthonormal)
    return np.asarray(cam.eye, float), d / np.linalg.norm(d, axis=-1, keepdims=True)


def test_perspective_correct_interpolation_on_a_slanted_quad():
    """The UV at a pixel is the UV of the point the pixel's ray hits, not the screen-affine guess."""
    m = quad(z0=-1.5, z1=1.5)  # tilted strongly in depth
    cam = Camera(eye=(0.0, 0.0, 4.0), target=(0, 0, 0), fov=60)
    W = H = 96
    fr = render(m, cam, Maps(), RenderOptions(width=W, height=H, lit=False))
    py, px = np.nonzero(fr.mask)
    o, d = pixel_ray(cam, W, H, px.astype(float), py.astype(float))
    # the quad's plane through (-1,-1,-1.5), (1,-1,-1.5), (1,1,1.5): n = (0, -3, 2)
    n = np.array([0.0, -3.0, 2.0])
    p0 = np.array([-1.0, -1.0, -1.5])
    t = ((p0 - o) @ n) / (d @ n)
    hit = o + t[:, None] * d
    uv_true = np.stack([(hit[:, 0] + 1) / 2, (hit[:, 1] + 1) / 2], axis=1)
    err = np.abs(fr.uv[py, px] - uv_true).max()
    assert err < 1e-4
    # an affine (screen-space) interpolation would put the texels elsewhere: screen barycentrics
    # are the perspective-correct ones times w, renormalized
    mvp = cam.projection(1.0, 0.5, 10) @ cam.view()
    frag = rasterize(m.vertices, m.faces, mvp, W, H)
    on = frag.mask
    w = (np.c_[m.vertices, np.ones(4)] @ mvp.T)[:, 3][m.faces[frag.face[on]]]
    b_screen = frag.bary[on] * w
    b_screen /= b_screen.sum(axis=1, keepdims=True)
    uv_affine = np.einsum("nk,nkj->nj", b_screen, m.uv[m.faces[frag.face[on]]])
    uv_persp = np.einsum("nk,nkj->nj", frag.bary[on], m.uv[m.faces[frag.face[on]]])
    assert np.abs(uv_persp - fr.uv.reshape(-1, 2)[on]).max() < 1e-6
    assert np.abs(uv_affine - uv_persp).max() > 0.05


def test_z_buffer_keeps_the_nearest_surface_whatever_the_order():
    near, far = quad(0.5, 0.5, 0.6), quad(-0.5, -0.5, 1.0)
    for first, second in [(near, far), (far, near)]:
        v = np.vstack([first.vertices, second.vertices])
        f = np.vstack([first.faces, second.faces + 4])
        frag = rasterize(v, f, (lambda c: c.projection(1, 0.5, 20) @ c.view())(Camera(eye=(0, 0, 5.0), target=(0, 0, 0))),
                         64, 64)
        near_ids = {0, 1} if first is near else {2, 3}
        centre = frag.face.reshape(64, 64)[32, 32]
        assert centre in near_ids
        assert np.isfinite(frag.depth[frag.mask]).all()


def test_near_plane_clipping_keeps_what_is_in_front():
    m = quad(size=50.0)
    cam = Camera(eye=(0.0, -3.0, 0.5), target=(0.0, 10.0, 0.0), fov=60, near=0.1, far=100)
    fr = render(m, cam, Maps(), RenderOptions(width=64, height=48, lit=False))
    assert fr.mask[-1].all() and not fr.mask[0].any()  # floor below the horizon only


def test_flat_normal_map_renders_like_no_map():
    m = quad(0.0, 0.6)
    cam = Camera(eye=(0.5, 0.3, 3.0), target=(0, 0, 0))
    flat = np.zeros((16, 16, 3), np.float32)
    flat[..., 2] = 1.0
    a = render(m, cam, Maps(), RenderOptions(width=80, height=60))
    b = render(m, cam, Maps(normal=flat), RenderOptions(width=80, height=60))
    assert np.abs(a.image - b.image).max() < 1e-5
    assert np.abs(a.normal - b.normal).max() < 1e-5


def test_trilinear_picks_the_level_the_footprint_predicts():
    """A plane seen at a grazing angle: the mip level is log2 of the texels per pixel."""
    m = quad(size=4.0)
    m = dataclasses.replace(m, uv=m.uv * 4)  # 4 repeats: 16 world units per ... texture tile
    cam = Camera(eye=(0.0, -6.0, 1.0), target=(0.0, 4.0, 0.0), fov=50)
    W, H, T = 128, 96, 256
    tex = np.random.default_rng(0).random((T, T, 3)).astype(np.float32)
    fr = render(m, cam, Maps(color=tex), RenderOptions(width=W, height=H, lit=False))
    py, px = np.nonzero(fr.mask[1:-1, 1:-1])
    py, px = py + 1, px + 1

    def uv_at(x, y):
        o, d = pixel_ray(cam, W, H, x, y)
        t = -o[2] / d[..., 2]
        hit = o + t[..., None] * d
        return (hit[..., :2] + 4) / 8 * 4

    base = uv_at(px.astype(float), py.astype(float))
    rho = np.maximum(np.linalg.norm((uv_at(px + 1.0, py.astype(float)) - base) * T, axis=-1),
                     np.linalg.norm((uv_at(px.astype(float), py + 1.0) - base) * T, axis=-1))
    expected = np.log2(np.maximum(rho, 1.0))
    got = fr.mip_level[py, px]
    assert expected.max() > 3  # the far end really is minified
    assert np.median(np.abs(got - expected)) < 0.05


def test_supersampling_reduces_edge_aliasing():
    m = Mesh(vertices=np.array([[-1, -0.8, 0], [0.9, -0.6, 0], [-0.3, 0.95, 0]], float), faces=np.array([[0, 1, 2]]),
             normals=np.tile([0.0, 0, 1], (3, 1)))
    cam = Camera(eye=(0, 0, 3.2), target=(0, 0, 0))

    def img(k):
        o = RenderOptions(width=64, height=64, supersample=k, lit=False, background=(0.0, 0.0, 0.0))
        return render(m, cam, Maps(), o).image[..., 0].astype(np.float64)

    ref = img(8)
    e1 = np.abs(img(1) - ref).mean()
    e4 = np.abs(img(4) - ref).mean()
    assert e4 < 0.5 * e1


def _parts(m):
    _, w = weld_positions(m.vertices)
    fw = w[m.faces]
    n = w.max() + 1
    a = np.concatenate([fw[:, 0], fw[:, 1]])
    b = np.concatenate([fw[:, 1], fw[:, 2]])
    _, lab = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)), directed=False)
    fl = lab[fw[:, 0]]
    out = []
    for p in np.unique(fl):
        vv = m.vertices[m.faces[fl == p]].reshape(-1, 3)
        out.append(((vv.min(0) + vv.max(0)) / 2, vv.max(0) - vv.min(0)))
    return out


def khronos_errors(name, convention=Convention.GL, ignore_sign=False, res=768):
    """Mean angle (degrees), per normal-mapped tile, between its rendered normals and those of
    the reference dome of its row, at the same offsets from their centres."""
    path = os.path.join(DATA, f"{name}.glb")
    m = load_mesh(path)
    if ignore_sign:
        t = m.tangents.copy()
        t[:, 3] = 1.0
        m = dataclasses.replace(m, tangents=t)
    v = decode_normal(file_texture(path, "normalTexture"), convention)
    v /= np.linalg.norm(v, axis=2, keepdims=True)
    lo, hi = m.bounds()
    c = (lo + hi) / 2
    half = max(hi[0] - lo[0], hi[1] - lo[1]) / 2 * 1.05
    dist = 200.0  # nearly orthographic: the same offset lands on the same pixel offset
    cam = Camera(eye=(c[0], c[1], dist), target=(c[0], c[1], 0), fov=2 * np.degrees(np.arctan(half / dist)))
    fr = render(m, cam, Maps(normal=v), RenderOptions(width=res, height=res, lit=False))
    P = cam.projection(1.0, dist - 5, dist + 5) @ cam.view()

    def pix(pts):
        h = np.c_[pts, np.ones(len(pts))] @ P.T
        ndc = h[:, :3] / h[:, 3:]
        return np.c_[(ndc[:, 0] + 1) / 2 * res, (1 - ndc[:, 1]) / 2 * res].astype(int)

    parts = _parts(m)
    domes = [p for p in parts if p[1][2] > 0.01 and abs(p[1][0] - 0.3) < 0.02]
    tiles = [p for p in parts if p[1][2] < 1e-3 and abs(p[1][0] - 0.3) < 0.02 and abs(p[1][1] - 0.3) < 0.02]
    g = np.linspace(-0.1, 0.1, 15)
    off = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    off = off[np.hypot(off[:, 0], off[:, 1]) < 0.11]
    errs = []
    for tc, _ in tiles:
        dc, dext = min((d for d in domes if abs(d[0][1] - tc[1]) < 0.05), key=lambda d: abs(d[0][0] - tc[0]))
        pd = pix(np.c_[dc[0] + off[:, 0], dc[1] + off[:, 1], np.full(len(off), dc[2] + dext[2] / 2)])
        pt = pix(np.c_[tc[0] + off[:, 0], tc[1] + off[:, 1], np.zeros(len(off))])
        nd = fr.normal[pd[:, 1], pd[:, 0]].astype(float)
        nt = fr.normal[pt[:, 1], pt[:, 0]].astype(float)
        cosang = (nd * nt).sum(1) / np.linalg.norm(nd, axis=1) / np.linalg.norm(nt, axis=1)
        errs.append(np.degrees(np.arccos(np.clip(cosang, -1, 1))).mean())
    return np.array(errs), len(domes), len(tiles)


def test_normal_tangent_test_tiles_shade_like_the_domes():
    """NormalTangentTest has no TANGENT: bakery's MikkTSpace frames decode its map right."""
    err, domes, tiles = khronos_errors("NormalTangentTest")
    assert domes == 15 and tiles == 15
    assert err.max() < 3.0, err
    wrong, _, _ = khronos_errors("NormalTangentTest", convention=Convention.DX)
    assert wrong.min() > 10.0


def test_normal_tangent_mirror_test_uses_the_file_tangents():
    m = load_mesh(os.path.join(DATA, "NormalTangentMirrorTest.glb"))
    assert m.tangents is not None and (m.tangents[:, 3] < 0).any()
    err, domes, tiles = khronos_errors("NormalTangentMirrorTest")
    assert tiles == 30 and err.max() < 3.0, err
    flipped, _, _ = khronos_errors("NormalTangentMirrorTest", convention=Convention.DX)
    assert flipped.min() > 10.0
    unsigned, _, _ = khronos_errors("NormalTangentMirrorTest", ignore_sign=True)
    assert unsigned.max() > 10.0  # the mirrored tiles go wrong when the sign is ignored


def test_preview_cli_image_aov_compare_and_turntable(tmp_path):
    low = tmp_path / "low.obj"
    save_obj(low, quad(0.0, 0.3))
    r = CliRunner().invoke(cli, ["preview", str(low), "-o", str(tmp_path / "p.png"), "--size", "64x48", "-q"])
    assert r.exit_code == 0, r.output
    img, _ = read_image(tmp_path / "p.png")
    assert img.shape == (48, 64, 3)
    r = CliRunner().invoke(cli, ["preview", str(low), "-o", str(tmp_path / "n.exr"), "--size", "64x48", "--aov", "normal"])
    assert r.exit_code == 0, r.output
    aov, attrs = read_image(tmp_path / "n.exr")
    assert aov.shape == (48, 64, 4) and attrs["bakery:aov"] == "normal"
    hitp = aov[..., 3] > 0
    assert np.allclose(np.linalg.norm(aov[hitp][:, :3], axis=1), 1, atol=1e-4)
    r = CliRunner().invoke(cli, ["preview", str(low), "-o", str(tmp_path / "bad.png"), "--aov", "normal"])
    assert r.exit_code == 2
    r = CliRunner().invoke(cli, ["preview", str(low), "--high", str(low), "--compare", "-o", str(tmp_path / "c.png"),
                                 "--size", "64x48"])
    assert r.exit_code == 0, r.output
    stats = json.loads((tmp_path / "c.json").read_text())
    assert stats["angle_deg"]["max"] < 1e-3 and stats["pixels"] > 0 and "flat" in stats
    sheet, _ = read_image(tmp_path / "c.png")
    # four 64x48 panels, each under a title strip, and a footer with the colour bar and statistics
    assert sheet.shape[1] == 128 and sheet.shape[0] > 96 and sheet.shape[2] == 3
    r = CliRunner().invoke(cli, ["preview", str(low), "-o", str(tmp_path / "t.png"), "--size", "32x32", "--turntable", "4"])
    assert r.exit_code == 0 and all((tmp_path / f"t_{i:03d}.png").exists() for i in range(4))
    again = CliRunner().invoke(cli, ["preview", str(low), "-o", str(tmp_path / "p.png")])
    assert again.exit_code == 1 and "--overwrite" in again.stderr


def test_renders_are_reproducible_to_the_byte(tmp_path):
    low = tmp_path / "low.obj"
    save_obj(low, quad(0.0, 0.3))
    for name in ("a.png", "b.png"):
        r = CliRunner().invoke(cli, ["preview", str(low), "-o", str(tmp_path / name), "--size", "64x48", "--env", "sky",
                                     "--supersample", "2", "-q"])
        assert r.exit_code == 0
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_bump_map_tilts_the_normal_by_the_height_slope():
    """A ramp h = s u on the quad [-1, 1]^2 (u = (x + 1) / 2): dh/dx = s / 2, so Blinn's normal is
    normalize(-s / 2, 0, 1)."""
    m = quad()
    s = 0.6
    u = (np.arange(64) + 0.5) / 64
    bump = np.tile(s * u[None, :], (64, 1))
    cam = Camera(eye=(0.0, 0.0, 4.0), target=(0, 0, 0), fov=30)
    fr = render(m, cam, Maps(bump=bump), RenderOptions(width=64, height=64, lit=False, filter="bilinear"))
    want = np.array([-s / 2, 0, 1]) / np.linalg.norm([-s / 2, 0, 1])
    inner = fr.mask.copy()
    inner[:, :8] = inner[:, -8:] = False  # away from the ramp's wrap-around at u = 0 / 1
    ang = np.degrees(np.arccos(np.clip(fr.normal[inner] @ want, -1, 1)))
    assert np.median(ang) < 0.5


def test_cube_map_faces_follow_the_largest_component():
    from bakery.preview.shade import cube_lookup, sky, sky_cube

    # six faces of constant colour: each axis direction must pick its own face
    faces = [np.full((8, 8, 3), i / 5.0, np.float32) for i in range(6)]
    axes = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    assert np.allclose(cube_lookup(faces, axes * 0.7 + 0.001)[:, 0], np.arange(6) / 5.0)
    # the procedural sky looked up through its cube matches the sky function itself
    d = np.random.default_rng(2).normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    away = np.abs(d[:, 1]) > 0.05  # off the sharp horizon line
    err = np.abs(cube_lookup(sky_cube(128), d) - sky(d))[away]
    assert np.median(err) < 0.01


def test_compare_sheet_is_titled_with_a_colour_bar_and_the_numbers():
    from bakery.preview.render import heat, labelled_sheet

    H, W = 120, 160
    panels = [np.full((H, W, 3), v, np.float32) for v in (0.2, 0.3, 0.4, 0.5)]
    stats = {"heat_scale_deg": 10.0, "angle_deg": {"mean": 1.0, "p95": 3.0},
             "flat": {"angle_deg": {"mean": 5.0, "p95": 9.0}}, "miss_pixels": 7}
    sheet = labelled_sheet(panels, stats, (0.05, 0.05, 0.05))
    assert sheet.shape[1] == 2 * W and sheet.shape[0] > 2 * H
    rows = np.flatnonzero(np.all(np.isclose(sheet[:, W // 2], 0.2), axis=1))
    top = rows[0]
    assert top > 0 and np.isclose(sheet[top:top + H, :W], 0.2).all()  # the panel is whole, under its title
    title = sheet[:top, :W]
    assert (title.max(axis=2) > 0.8).sum() > 20  # white text on the strip
    footer = sheet[2 * (H + top):]
    ramp = heat(np.linspace(0, 10, 50), 10.0)
    red = np.isclose(footer[..., None, :], ramp[None, None, 20:30], atol=0.02).all(axis=-1).any(axis=-1)
    assert red.sum() > 10  # the colour bar
    magenta = (footer[..., 0] > 0.6) & (footer[..., 1] < 0.2) & (footer[..., 2] > 0.6)
    assert magenta.sum() > 5  # the misses' line, in their colour


def _noisy_normals(rng, size: int) -> np.ndarray:
    """A (size, size, 3) float32 normal map of unit vectors tilted at random about +Z."""
    n = rng.normal(size=(size, size, 3)).astype(np.float32) * 0.2
    n[..., 2] = 1
    return n / np.linalg.norm(n, axis=2, keepdims=True)


@pytest.mark.parametrize("filt", ["trilinear", "bilinear", "nearest"])
def test_compiled_inner_loops_give_the_same_bytes(filt, monkeypatch):
    """The numba scanline/z-buffer and texture lookups against the numpy ones: the same frame,
    to the byte, with maps, supersampling and a displaced mesh's many small triangles."""
    from bakery.preview import jit
    from bakery.preview.camera import orbit
    from bakery.preview.render import Maps, RenderOptions, prepare, render
    from bakery.scenes import displaced_sphere, uv_sphere

    if not jit.available():
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(5)
    maps = Maps(normal=_noisy_normals(rng, 64), color=rng.random((64, 64, 3)).astype(np.float32))
    for mesh, K in ((uv_sphere(48, 24), 2), (uv_sphere(48, 24), 3), (displaced_sphere(4), 1)):
        if mesh.uv is None:
            mesh = dataclasses.replace(mesh, uv=mesh.vertices[:, :2] * 0.5 + 0.5)
        cam = orbit(mesh.vertices, 40, 25)
        prep = prepare(mesh, maps, filt)
        opts = RenderOptions(width=96, height=80, supersample=K, filter=filt)
        fast = render(prep, cam, options=opts)
        monkeypatch.setenv("BAKERY_NO_JIT", "1")
        slow = render(prep, cam, options=opts)
        monkeypatch.delenv("BAKERY_NO_JIT")
        for name in ("normal", "depth", "uv", "mip_level", "mask"):
            assert np.array_equal(getattr(fast, name), getattr(slow, name)), name
        if K == 1:
            assert np.array_equal(fast.image, slow.image)
        else:  # the K x K block means may round apart in the last bit (one 8-bit level at most)
            assert np.abs(fast.image - slow.image).max() <= 1e-6


def test_compiled_shading_matches_without_maps_unlit_and_with_lights(monkeypatch):
    from bakery.preview.camera import orbit
    from bakery.preview.render import Maps, RenderOptions, prepare, render
    from bakery.preview.shade import Light
    from bakery.scenes import uv_sphere

    mesh = uv_sphere(40, 20)
    cam = orbit(mesh.vertices, 10, 30)
    rng = np.random.default_rng(2)
    cases = [(Maps(), RenderOptions(width=80, height=64)),
             (Maps(color=rng.random((32, 32, 3)).astype(np.float32)), RenderOptions(width=80, height=64, lit=False)),
             (Maps(), RenderOptions(width=80, height=64, cull_backfaces=True,
                                    lights=(Light((2.0, 1.0, 3.0), 5.0), Light((-3.0, 0.5, 1.0), 2.0))))]
    for maps, opts in cases:
        prep = prepare(mesh, maps, opts.filter)
        fast = render(prep, cam, options=opts)
        monkeypatch.setenv("BAKERY_NO_JIT", "1")
        slow = render(prep, cam, options=opts)
        monkeypatch.delenv("BAKERY_NO_JIT")
        for name in ("image", "normal", "depth", "uv", "mip_level", "mask"):
            assert np.array_equal(getattr(fast, name), getattr(slow, name)), name


def _ground(n=9, length=8.0):
    """A long textured ground plane (z = 0), n x n vertices."""
    g = np.linspace(-1, 1, n)
    X, Y = np.meshgrid(g, g * length)
    q = np.arange(n * n).reshape(n, n)
    f = np.r_[np.c_[q[:-1, :-1].ravel(), q[:-1, 1:].ravel(), q[1:, 1:].ravel()],
              np.c_[q[:-1, :-1].ravel(), q[1:, 1:].ravel(), q[1:, :-1].ravel()]]
    return Mesh(vertices=np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)], faces=f,
                uv=np.c_[(X.ravel() + 1) / 2, (Y.ravel() / length + 1) / 2])


def test_frames_rendered_in_bands_equal_the_numpy_path(monkeypatch):
    """The compiled path renders in bands of sample rows (scanned row-parallel, mip levels with
    rows of context, shaded straight into the frame): with bands a few rows high, every band
    edge among the pixels, the frames equal the numpy renderer's, to the byte at one sample per
    pixel. Cases: a sphere at 1x, 2x2 and 3x3; a ground plane the near plane cuts; a ground plane
    whose first bands magnify the colour map (one mip level) and whose later bands minify it
    (two levels mixed), so the first bands are shaded again in float64 colour, as one lookup of
    the whole frame does; the same with AO, light and bump maps; a vertex-coloured sphere with a
    normal map, an AO map and a light map; a sphere with normal, bump and colour maps at 2x2; and
    a sphere with 8^2 colour, AO, light and bump maps, magnified everywhere, so shaded with
    numpy's float32 products and differences throughout; a sphere reflecting the sky and a
    random cube map, from above and below."""
    from bakery.preview import jit
    from bakery.preview import render as render_mod
    from bakery.preview.camera import orbit
    from bakery.preview.render import prepare
    from bakery.scenes import uv_sphere

    if not jit.available():
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(7)
    n = _noisy_normals(rng, 64)
    maps = Maps(normal=n, color=rng.random((128, 128, 3)).astype(np.float32))
    sphere = uv_sphere(40, 20)
    cases = [(sphere, orbit(sphere.vertices, 40, 25), K, Maps(normal=n, color=maps.color)) for K in (1, 2, 3)]
    ground = _ground()
    cases.append((ground, Camera(eye=(0.0, -9.0, 0.4), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0), fov=50.0,
                                 near=1.5, far=30.0), 1, Maps(color=maps.color)))
    upside_down = Camera(eye=(0.0, -8.6, 0.4), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, -1.0), fov=50.0)
    small = maps.color[::4, ::4].copy()  # 32^2: magnified near the camera
    vertex_coloured = dataclasses.replace(sphere, colors=rng.random((len(sphere.vertices), 3)))
    ao, light = rng.random((32, 32)), 2 * rng.random((32, 32))
    cases.append((vertex_coloured, orbit(sphere.vertices, 40, 25), 1, Maps(normal=n, ao=ao, light=light)))
    bump = 0.02 * rng.random((32, 32))
    cases.append((sphere, orbit(sphere.vertices, 40, 25), 2, Maps(normal=n, bump=bump, color=maps.color)))
    tiny = Maps(color=small[::4, ::4].copy(), ao=ao[::4, ::4].copy(), light=light[::4, ::4].copy(),
                bump=bump[::4, ::4].copy())
    cases.append((sphere, orbit(sphere.vertices, 40, 25), 1, tiny))  # 8^2 maps magnified: float32 products
    cases.append((ground, upside_down, 1, Maps(color=small)))
    cases.append((ground, upside_down, 1, Maps(color=small, ao=ao, light=light, bump=bump)))
    calls = []
    band = render_mod._render_band
    monkeypatch.setattr(render_mod, "_render_band", lambda *a, **k: calls.append(band(*a, **k)) or calls[-1])
    cube = [rng.random((16, 16, 3)).astype(np.float32) for _ in range(6)]
    for env in ("sky", cube):  # reflections, seen from below too (every cube face)
        for elevation in (25, -60):
            cases.append((sphere, orbit(sphere.vertices, 130, elevation), 1, Maps(normal=n), env))
    for mesh, cam, K, m, *env in cases:
        prep = prepare(mesh, m, "trilinear")
        opts = RenderOptions(width=60, height=45, supersample=K, env=env[0] if env else None,
                             material=Material(reflect=0.6 if env else 0.0))
        monkeypatch.setenv("BAKERY_NO_JIT", "1")
        slow = render(prep, cam, options=opts)
        monkeypatch.delenv("BAKERY_NO_JIT")
        bands = {}
        for rows in (1, 3, 1000):  # bands of K, 3K sample rows, and one band
            monkeypatch.setattr(render_mod, "BAND_SAMPLES", 60 * K * rows * K)
            calls.clear()
            fast = render(prep, cam, options=opts)
            bands[rows] = len(calls)
            for name in ("normal", "depth", "uv", "mip_level", "mask"):
                assert np.array_equal(getattr(fast, name), getattr(slow, name)), (name, K, rows)
            if K == 1:
                assert np.array_equal(fast.image, slow.image), rows
            else:
                assert np.abs(fast.image - slow.image).max() <= 1e-6
        if cam is upside_down:  # these cases shaded their magnified bands again
            assert bands[3] > 15 and bands[1000] == 1 and slow.mip_level[slow.mask].max() > 1
