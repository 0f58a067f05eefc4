"""The texturing map set against exact answers: curvature, position, bent normals, ID, opacity,
material transfer, UDIM tiles, creases of highs without normals."""

import json
import os

import numpy as np
import pytest
from click.testing import CliRunner

from bakery.config import BakeOptions, MapKind
from bakery.conventions import texel_centers_uv
from bakery.io.imageio import read_image
from bakery.mesh import Mesh, load_mesh, save_obj, save_ply
from bakery.pipeline import bake_meshes
from bakery.scenes import RoundedBox, Torus, Trench, hard_cube, sphere, tube, uv_sphere
from cli.main import cli


def _opts(res, maps, **kw):
    kw.setdefault("width", res)
    return BakeOptions(height=res, maps=frozenset(MapKind(m) for m in maps), **kw)


def _rel_error(h, truth, r):
    sel = np.abs(truth) > 0.1 / r
    return np.abs((h[sel] - truth[sel]) / truth[sel]).mean()


@pytest.mark.parametrize("r", [0.5, 2.0])
def test_curvature_of_a_sphere_is_one_over_r(r):
    high = sphere(r, 140)  # 235,200 triangles
    assert high.n_faces > 200_000
    res = bake_meshes(high, uv_sphere(24, 12, radius=r), _opts(128, ["curvature"], front=(0.02 * r, False),
                                                                 rear=(0.02 * r, False)))
    h = res.images["curvature"][res.hit]
    assert _rel_error(h, np.full_like(h, 1 / r), r) <= 0.02 and (h > 0).all()
    rep = res.report["curvature"]
    assert rep["units"] == "1/mesh" and abs(rep["scale"] - 1 / r) < 0.05 / r


def test_curvature_of_a_cylinder_is_one_over_2r():
    r = 0.7
    high = tube(r, 2.0, nu=1000, nv=100)
    res = bake_meshes(high, tube(r, 2.0, nu=32, nv=2), _opts(128, ["curvature"], front=(0.02, False),
                                                              rear=(0.02, False)))
    h = res.images["curvature"][res.hit]
    assert _rel_error(h, np.full_like(h, 1 / (2 * r)), r) <= 0.02 and (h > 0).all()


def test_curvature_of_a_torus_changes_sign_on_its_inner_side():
    torus = Torus(1.0, 0.6)
    high = torus.mesh(500, 250)
    res = bake_meshes(high, torus.mesh(48, 24), _opts(256, ["curvature", "position"], front=(0.05, False),
                                                       rear=(0.05, False)))
    hit = res.hit
    h = res.images["curvature"][hit]
    truth = torus.mean_curvature_at(res.images["position"][hit].astype(np.float64))
    assert truth.min() < -0.3 and truth.max() > 0.8  # both signs are there
    assert _rel_error(h, truth, 0.6) <= 0.02
    clear = np.abs(truth) > 0.02  # the sign right everywhere it is not zero
    assert (np.sign(h[clear]) == np.sign(truth[clear])).all()


def test_curvature_reads_zero_on_flat_faces_and_a_ridge_of_the_bevels_width():
    r = 0.2
    high = RoundedBox((1.0, 1.0, 1.0), r).mesh(48, 16)
    res = bake_meshes(high, hard_cube(), _opts(384, ["curvature", "position"], front=(0.1, False),
                                                rear=(0.3, False)))
    hit = res.hit
    h = res.images["curvature"]
    p = res.images["position"].astype(np.float64)
    inner = 1.0 - r
    beyond = (np.abs(p) > inner + 1e-9).sum(axis=-1)
    flat = hit & (beyond <= 1)  # the hit is on a face's flat part
    bevel = hit & (beyond >= 2)
    from scipy import ndimage

    # a texel away from where flat meets bevel, the flat faces read 0 and the bevels their 1/(2r)
    edge = ndimage.binary_dilation(bevel, iterations=1) & ndimage.binary_dilation(flat, iterations=1)
    assert np.abs(h[flat & ~edge]).max() < 1e-3
    ridge = hit & (h > 0.5 / (2 * r))
    assert ((ridge ^ bevel) & hit & ~edge).sum() == 0  # the ridge is the bevel, to a texel


def test_position_is_the_surface_point():
    """A tilted plane, which its mesh is exactly: each texel's position is the analytic hit."""
    n = np.array([0.2, -0.3, 1.0])
    n /= np.linalg.norm(n)
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    v[:, 2] = 0.3 - (n[0] * v[:, 0] + n[1] * v[:, 1]) / n[2]
    high = Mesh(vertices=v + [1e3, -2e3, 50.0], faces=np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile(n, (4, 1)))
    lv = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float) + [1e3, -2e3, 50.0]
    low = Mesh(vertices=lv, faces=np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0, 0, 1.0], (4, 1)),
               uv=lv[:, :2] - [1e3, -2e3])
    res = bake_meshes(high, low, _opts(64, ["position"], front=(1.0, False), rear=(1.0, False)))
    u, vv = texel_centers_uv(64, 64)
    U, V = np.meshgrid(u, vv)
    x, y = U + 1e3, V - 2e3
    z = 50.0 + 0.3 - (n[0] * U + n[1] * V) / n[2]
    truth = np.stack([x, y, z], -1)
    diag = high.diagonal()
    assert np.abs(res.images["position"] - truth).max() < 1e-5 * diag
    assert res.report["position"]["box"][0][0] == pytest.approx(1e3)


def test_bent_normals_on_a_trench_point_to_the_open_sky():
    trench = Trench(1.0)
    kw = dict(front=(0.01, False), rear=(0.01, False), ao_rays=256, ao_distance=(1000.0, False), width=64)
    res = bake_meshes(trench.high(), trench.low(), _opts(16, ["ao", "bent_normal"], **kw))
    rays_with = res.report["counts"]["ao_rays"]
    alone = bake_meshes(trench.high(), trench.low(), _opts(16, ["ao"], **kw))
    assert rays_with == alone.report["counts"]["ao_rays"]  # bent normals share the AO rays
    assert np.array_equal(res.images["ao"], alone.images["ao"])
    # the truth: the cosine-weighted mean of the unoccluded directions, integrated on a fine grid
    th = (np.arange(2000) + 0.5) / 2000 * np.pi / 2
    ph = (np.arange(4000) + 0.5) / 4000 * 2 * np.pi
    TH, PH = np.meshgrid(th, ph, indexing="ij")
    d = np.stack([np.sin(TH) * np.cos(PH), np.sin(TH) * np.sin(PH), np.cos(TH)], -1)
    w = np.cos(TH) * np.sin(TH)  # cos theta times the solid angle's sin theta
    _, v = texel_centers_uv(16, 16)
    errors = []
    for i in range(16):
        y = v[i]
        dy, dz = d[..., 1], d[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(dy < 0, y / -dy, np.where(dy > 0, (1 - y) / dy, np.inf))
        free = ~(t * dz < trench.h)
        m = (d * (w * free)[..., None]).sum(axis=(0, 1))
        truth = m / np.linalg.norm(m)
        baked = res.images["bent_normal"][i].astype(np.float64)  # tangent space of the floor: T +x, B +y, N +z
        cos = np.clip((baked * truth).sum(-1) / np.linalg.norm(baked, axis=-1), -1, 1)
        errors.append(np.degrees(np.arccos(cos)))
        # the texels of a row (the same point of the trench): their mean direction converges on it
        row = baked.mean(axis=0)
        assert np.degrees(np.arccos(np.clip(row @ truth / np.linalg.norm(row), -1, 1))) < 0.3
    # each texel's 256 rays: 1 degree off on average (the estimate's own noise, as AO's RMS)
    assert np.mean(errors) < 1.0, np.mean(errors)


def _two_material_scene(folder, ext="obj"):
    """Two parts side by side, each its own material: left 'Steel', right 'Rubber'."""
    text = ("mtllib high.mtl\nv 0 0 0\nv 0.5 0 0\nv 0.5 1 0\nv 0 1 0\nv 1 0 0\nv 1 1 0\nvn 0 0 1\n"
            "o left\nusemtl Steel\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n"
            "o right\nusemtl Rubber\nf 2//1 5//1 6//1\nf 2//1 6//1 3//1\n")
    (folder / "high.obj").write_text(text)
    (folder / "high.mtl").write_text("newmtl Steel\nKd 0.8 0.8 0.8\nnewmtl Rubber\nKd 0.1 0.1 0.1\n")
    # a low quad whose UVs turn the layout a little, so chart texels straddle the parts' border
    (folder / "low.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0.02 0\nvt 1 0.03\nvt 0.97 1\nvt 0 0.98\n"
                                    "vn 0 0 1\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n")


def test_id_is_one_flat_colour_per_material_never_a_blend(tmp_path):
    from bakery.bake.surface import name_color

    _two_material_scene(tmp_path)
    for src in ("material", "part"):
        r = CliRunner().invoke(cli, ["bake", str(tmp_path / "high.obj"), "--low", str(tmp_path / "low.obj"), "-o",
                                     str(tmp_path / src), "--res", "64", "--maps", "id", "--supersample", "4",
                                     "--front", "0.01", "--rear", "0.01", "--id-source", src, "-q"])
        assert r.exit_code == 0, r.output
        img, _ = read_image(tmp_path / src / "id.png")
        rep = json.loads((tmp_path / src / "report.json").read_text())
        names = ["Steel", "Rubber"] if src == "material" else ["left", "right"]
        assert [e["name"] for e in rep["id"]["table"]] == names
        colors = {tuple(name_color(n)) for n in names}
        got = {tuple(c) for c in np.rint(img.reshape(-1, 3) * 255).astype(int)}
        assert got == colors  # every texel one of the two colours: no blend at the border
    # the same material name is the same colour in another file and format
    gltf = _glb_plane(tmp_path / "other.glb", material_name="Steel")
    m = load_mesh(gltf)
    assert m.materials[0].name == "Steel"
    from bakery.bake.surface import id_table

    assert id_table(m, "material").table[0]["color"] == list(name_color("Steel"))


def test_opacity_is_the_fraction_of_samples_that_hit(tmp_path):
    # a high covering the left half of the low: texels over its edge are partly covered
    high = Mesh(vertices=np.array([[0, 0, 0], [0.5, 0, 0], [0.5, 1, 0], [0, 1, 0]], float),
                faces=np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0, 0, 1.0], (4, 1)))
    low = Mesh(vertices=np.array([[0, 0, 0.001], [1, 0, 0.001], [1, 1, 0.001], [0, 1, 0.001]]),
               faces=np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0, 0, 1.0], (4, 1)),
               uv=np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
    res = bake_meshes(high, low, _opts(10, ["opacity"], front=(0.01, False), rear=(0.01, False), supersample=4))
    op = res.images["opacity"]
    u, _ = texel_centers_uv(10, 10)
    # texel j spans x in [j/10, (j+1)/10]; its 4 sample columns at (j + (k + 0.5)/4)/10
    cols = (np.arange(10)[:, None] + (np.arange(4)[None] + 0.5) / 4) / 10
    truth = (cols < 0.5).mean(axis=1)
    assert np.allclose(op, truth[None, :], atol=1e-6)


def _png(path, img, bits=8):
    from bakery.io.imageio import write_image

    write_image(path, img, bits=bits, linear=True)
    return path.read_bytes()


def _glb_plane(path, *, material_name="plane", normal_png=None, mr_png=None, uv_rotated=False):
    """A unit plane z = 0 as a GLB with a material (UV = xy, or turned 90 degrees)."""
    from bakery.io.export import save_glb

    n = 8
    x, y = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1), indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    f = np.concatenate([np.stack([a, a + n + 1, a + n + 2], 1), np.stack([a, a + n + 2, a + 1], 1)])
    uv = np.stack([v[:, 1], 1.0 - v[:, 0]], 1) if uv_rotated else v[:, :2].copy()
    mesh = Mesh(vertices=v, faces=f, normals=np.tile([0, 0, 1.0], (len(v), 1)), uv=uv)
    textures = {"metallic_roughness": mr_png} if mr_png else {}
    save_glb(path, mesh, None, normal_png, textures=textures)
    if material_name != "baked":  # name the material
        import struct

        data = bytearray(path.read_bytes())
        jlen = struct.unpack("<I", data[12:16])[0]
        doc = json.loads(data[20:20 + jlen])
        doc["materials"][0]["name"] = material_name
        js = json.dumps(doc, separators=(",", ":")).encode()
        js += b" " * (-len(js) % 4)
        rest = data[20 + jlen:]
        path.write_bytes(struct.pack("<III", 0x46546C67, 2, 20 + len(js) + len(rest)) + struct.pack(
            "<II", len(js), 0x4E4F534A) + js + rest)
    return path


def _quad_low():
    return Mesh(vertices=np.array([[0, 0, 0.001], [1, 0, 0.001], [1, 1, 0.001], [0, 1, 0.001]]),
                faces=np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0, 0, 1.0], (4, 1)),
                uv=np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))


def test_roughness_and_metallic_are_the_high_materials(tmp_path):
    from bakery.bake.sampling import sample_bilinear

    size = 32
    yy, xx = np.meshgrid((np.arange(size) + 0.5) / size, (np.arange(size) + 0.5) / size, indexing="ij")
    tex = np.stack([np.zeros_like(xx), 0.2 + 0.6 * xx, np.abs(np.sin(3 * yy))], -1).astype(np.float32)
    glb = _glb_plane(tmp_path / "high.glb", mr_png=_png(tmp_path / "mr.png", tex))
    high = load_mesh(glb)
    res = bake_meshes(high, _quad_low(), _opts(48, ["roughness", "metallic"], front=(0.01, False),
                                               rear=(0.01, False)))
    decoded, _ = read_image(tmp_path / "mr.png")
    u, v = texel_centers_uv(48, 48)
    U, V = np.meshgrid(u, v)
    truth = sample_bilinear(decoded, np.stack([U.ravel(), V.ravel()], 1)).reshape(48, 48, -1)
    assert np.abs(res.images["roughness"] - truth[..., 1]).max() <= 1 / 255
    assert np.abs(res.images["metallic"] - truth[..., 2]).max() <= 1 / 255


@pytest.mark.parametrize("rotated", [False, True])
def test_the_high_normal_map_is_baked_in(tmp_path, rotated):
    """A flat high with a normal texture (its UVs turned 90 degrees or not): the low's map is the
    texture's normals carried from the high's tangent frame into the low's."""
    from bakery.bake.sampling import sample_bilinear
    from bakery.conventions import decode_normal

    size = 32
    yy, xx = np.meshgrid((np.arange(size) + 0.5) / size, (np.arange(size) + 0.5) / size, indexing="ij")
    nt = np.stack([0.4 * np.sin(6 * xx), 0.3 * np.cos(5 * yy), np.ones_like(xx)], -1)
    nt /= np.linalg.norm(nt, axis=-1, keepdims=True)
    png = _png(tmp_path / "n.png", (0.5 * nt + 0.5).astype(np.float32), bits=16)
    high = load_mesh(_glb_plane(tmp_path / "high.glb", normal_png=png, uv_rotated=rotated))
    res = bake_meshes(high, _quad_low(), _opts(40, ["normal"], front=(0.01, False), rear=(0.01, False)))
    u, v = texel_centers_uv(40, 40)
    U, V = np.meshgrid(u, v)
    huv = np.stack([V.ravel(), 1.0 - U.ravel()], 1) if rotated else np.stack([U.ravel(), V.ravel()], 1)
    decoded, _ = read_image(tmp_path / "n.png")
    t = decode_normal(sample_bilinear(decoded, huv)[:, :3])
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    if rotated:  # the high's T = d(xyz)/du_h = +y, B = -x: the low's frame is T = +x, B = +y
        t = np.stack([-t[:, 1], t[:, 0], t[:, 2]], 1)
    baked = res.images["normal"].reshape(-1, 3)
    cos = np.clip((baked * t).sum(1) / np.linalg.norm(baked, axis=1), -1, 1)
    assert np.degrees(np.arccos(cos)).max() < 0.05
    off = bake_meshes(high, _quad_low(), _opts(40, ["normal"], front=(0.01, False), rear=(0.01, False),
                                               high_normal_maps=False))
    assert np.allclose(off.images["normal"], [0, 0, 1], atol=1e-6)


def _udim_scene():
    from bakery.scenes import heightfield_high

    h = heightfield_high(48)
    shifts = [(0, 0), (1, 0), (0, 1)]
    V = np.concatenate([h.vertices + [dx, dy, 0] for dx, dy in shifts])
    F = np.concatenate([h.faces + k * len(h.vertices) for k in range(3)])
    high = Mesh(vertices=V, faces=F, normals=np.concatenate([h.normals] * 3))
    q = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    lv = np.concatenate([q + [dx, dy, 0] for dx, dy in shifts])
    lf = np.concatenate([np.array([[0, 1, 2], [0, 2, 3]]) + 4 * k for k in range(3)])
    low = Mesh(vertices=lv, faces=lf, normals=np.tile([0, 0, 1.0], (12, 1)), uv=lv[:, :2].copy())
    return high, low, shifts


def test_udim_tiles_equal_each_tile_baked_alone():
    high, low, shifts = _udim_scene()
    opts = _opts(48, ["normal", "height", "ao"], front=(0.1, False), rear=(0.1, False), ao_rays=8, supersample=2)
    res = bake_meshes(high, low, opts)
    assert res.report["udim"]["tiles"] == [1001, 1002, 1011]
    tiles = {n: images for n, images, *_ in res.tiles}
    for k, (dx, dy) in enumerate(shifts):
        part = Mesh(vertices=low.vertices[4 * k:4 * k + 4], faces=np.array([[0, 1, 2], [0, 2, 3]]),
                    normals=low.normals[:4], uv=low.uv[4 * k:4 * k + 4] - [dx, dy])
        alone = bake_meshes(high, part, opts)
        number = 1001 + dx + 10 * dy
        for name in ("normal", "height", "ao"):
            assert np.array_equal(tiles[number][name], alone.images[name]), (number, name)


def test_udim_files_and_bad_layouts(tmp_path):
    high, low, _ = _udim_scene()
    save_ply(tmp_path / "high.ply", high)
    save_obj(tmp_path / "low.obj", low)
    args = ["bake", str(tmp_path / "high.ply"), "--low", str(tmp_path / "low.obj"), "--res", "32", "--front", "0.1",
            "--rear", "0.1", "--maps", "normal,height", "-q"]
    r = CliRunner().invoke(cli, args + ["-o", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    files = sorted(os.listdir(tmp_path / "o"))
    assert files == sorted([f"{m}.{t}.{e}" for m, e in (("normal", "png"), ("height", "exr"))
                            for t in (1001, 1002, 1011)] + ["report.json"])
    r = CliRunner().invoke(cli, args + ["-o", str(tmp_path / "off"), "--udim", "off"])
    assert r.exit_code == 1 and "--udim auto" in r.stderr and not (tmp_path / "off").exists()
    bad = Mesh(vertices=low.vertices, faces=low.faces, normals=low.normals, uv=low.uv + [0.5, 0])
    save_obj(tmp_path / "straddle.obj", bad)
    r = CliRunner().invoke(cli, ["bake", str(tmp_path / "high.ply"), "--low", str(tmp_path / "straddle.obj"), "-o",
                                 str(tmp_path / "s"), "--res", "16"])
    lines = r.stderr.strip().splitlines()
    assert r.exit_code == 1 and len(lines) == 1 and "straddle a UDIM tile border" in lines[0]
    assert "6 triangles" in lines[0] and not (tmp_path / "s").exists()


def _box_and_wedge():
    """A box and a wedge, welded (shared vertices across their creases), no normals."""
    import trimesh

    box = trimesh.creation.box(extents=(1, 1, 1))
    wedge = trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [0, 1, 1]],
                            faces=[[0, 2, 1], [1, 2, 3], [0, 1, 4], [2, 5, 3], [0, 4, 2], [2, 4, 5], [1, 3, 4],
                                   [3, 5, 4]])
    wedge.fix_normals()
    wedge.apply_translation([2, 0, 0])
    both = trimesh.util.concatenate([box, wedge])
    both = both.subdivide().subdivide()  # creases between many welded faces
    return Mesh(vertices=np.asarray(both.vertices, float), faces=np.asarray(both.faces, np.int64))


def test_creases_of_a_high_without_normals_stay_sharp(tmp_path):
    high = _box_and_wedge()
    save_ply(tmp_path / "high.ply", high)
    r = CliRunner().invoke(cli, ["bake", str(tmp_path / "high.ply"), "--low", str(tmp_path / "high.ply"), "-o",
                                 str(tmp_path / "o"), "--res", "256", "--maps", "object_normal,position", "--uv",
                                 "box", "--front", "0.01", "--rear", "0.01", "-q"])
    assert r.exit_code == 0, r.output
    n, _ = read_image(tmp_path / "o" / "object_normal.exr" if os.path.exists(tmp_path / "o" / "object_normal.exr")
                      else tmp_path / "o" / "object_normal.png")
    p, _ = read_image(tmp_path / "o" / "position.exr")
    low = load_mesh(tmp_path / "o" / "low.obj")
    from bakery.bake.texels import UVRaster

    cov = np.zeros((256, 256), bool)
    raster = UVRaster(low.uv[low.faces], 256, 256)
    face = np.full(256 * 256, -1)
    for band in raster.bands:
        tile = raster.rasterize(*band)
        face[tile.texel] = tile.face
        cov.reshape(-1)[tile.texel] = True
    fn = np.cross(*(low.vertices[low.faces][:, k] - low.vertices[low.faces][:, 0] for k in (1, 2)))
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    want = fn[face.reshape(256, 256)[cov]]
    got = (n[cov] * 2 - 1)
    got /= np.linalg.norm(got, axis=1, keepdims=True)
    err = np.degrees(np.arccos(np.clip((want * got).sum(1), -1, 1)))
    # within a texel of a crease: where a neighbouring texel lies on another face of the solid

    fid = np.full((256, 256), -1)
    fid[cov] = np.argmax(np.abs(want) @ np.eye(3), 1) * 10 + np.sign(want[np.arange(len(want)),
                                                                       np.argmax(np.abs(want), 1)]).astype(int)
    near = np.zeros((256, 256), bool)
    for shift in ((0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (-1, -1), (1, -1), (-1, 1)):
        other = np.roll(fid, shift, axis=(0, 1))
        near |= (other != fid) & (other >= 0)
    assert np.percentile(err[~near[cov]], 100) < 0.01, err[~near[cov]].max()


def test_a_light_map_over_a_floor_meeting_a_wall_is_exact_to_the_wall(tmp_path):
    # floor z = 0 for y in [0, 1] meeting a wall y = 0 (welded), 4 x 4 cells each, no normals
    k = 4
    s = np.linspace(0, 1, k + 1)
    X, Y = np.meshgrid(s, s, indexing="ij")
    floor = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], 1)
    wall = np.stack([X.ravel(), np.zeros(X.size), Y.ravel()], 1)
    i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    a = (i * (k + 1) + j).ravel()
    quads = lambda o, flip: (np.concatenate([np.stack([a, a + k + 1, a + k + 2], 1),  # noqa: E731
                                             np.stack([a, a + k + 2, a + 1], 1)]) + o)[:, ::-1 if flip else 1]
    V = np.concatenate([floor, wall])
    F = np.concatenate([quads(0, False), quads(len(floor), True)])
    from bakery.mesh import weld_positions

    uniq, inv = weld_positions(V)
    high = Mesh(vertices=uniq, faces=inv[F])
    assert high.normals is None
    save_ply(tmp_path / "high.ply", high)
    save_obj(tmp_path / "low.obj", Mesh(vertices=np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]),
                                        faces=np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0, 0, 1.0], (4, 1)),
                                        uv=np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])))
    light, I = np.array([0.5, 0.6, 0.4]), 1.0
    res_n = 64
    r = CliRunner().invoke(cli, ["bake", str(tmp_path / "high.ply"), "--low", str(tmp_path / "low.obj"), "-o",
                                 str(tmp_path / "o"), "--res", str(res_n), "--maps", "light", "--light",
                                 "0.5,0.6,0.4,1", "--front", "0.01", "--rear", "0.01", "-q"])
    assert r.exit_code == 0, r.output
    E, _ = read_image(tmp_path / "o" / "light.exr")
    u, v = texel_centers_uv(res_n, res_n)
    U, Vv = np.meshgrid(u, v)
    to = light - np.stack([U, Vv, np.zeros_like(U)], -1)
    s2 = (to ** 2).sum(-1)
    truth = I * to[..., 2] / np.sqrt(s2) / s2
    away = Vv > 1.0 / res_n  # up to a texel from the wall
    assert (np.abs(E[..., 0] - truth) / truth)[away].max() < 0.005


def test_bad_input_is_one_line_and_nothing_written(tmp_path):
    save_ply(tmp_path / "high.ply", uv_sphere(16, 8))
    save_obj(tmp_path / "low.obj", uv_sphere(16, 8))
    base = ["bake", str(tmp_path / "high.ply"), "--low", str(tmp_path / "low.obj"), "--res", "16"]
    for extra, words in ((["--maps", "id", "--id-source", "material"], "--id-source material needs materials"),
                         (["--maps", "curvature", "--curvature-scale", "0"], "--curvature-scale"),
                         (["--maps", "roughness"], "has none")):
        out = tmp_path / extra[1]
        r = CliRunner().invoke(cli, base + extra + ["-o", str(out)])
        lines = r.stderr.strip().splitlines()
        assert r.exit_code == 1 and len(lines) == 1 and words in lines[0], (extra, r.output)
        assert not out.exists()


def test_painter_names_and_the_low_glb_carries_ao_and_emissive(tmp_path):
    _two_material_scene(tmp_path)
    (tmp_path / "high.mtl").write_text("newmtl Steel\nKd 0.8 0.8 0.8\nKe 1 0.5 0\nnewmtl Rubber\nKd 0.1 0.1 0.1\n")
    r = CliRunner().invoke(cli, ["bake", str(tmp_path / "high.obj"), "-o", str(tmp_path / "o"), "--res", "32",
                                 "--faces", "8", "--maps", "normal,ao,curvature,id,emissive,object_normal",
                                 "--ao-rays", "4", "--names", "painter", "--name", "crate", "-q"])
    assert r.exit_code == 0, r.output
    files = set(os.listdir(tmp_path / "o"))
    assert {"crate_normal_base.png", "crate_ambient_occlusion.png", "crate_curvature.png", "crate_id.png",
            "crate_world_space_normals.png", "crate_low.glb", "crate_report.json"} <= files
    import struct

    data = (tmp_path / "o" / "crate_low.glb").read_bytes()
    doc = json.loads(data[20:20 + struct.unpack("<I", data[12:16])[0]])
    mat = doc["materials"][0]
    assert "occlusionTexture" in mat and "emissiveTexture" in mat and "normalTexture" in mat
