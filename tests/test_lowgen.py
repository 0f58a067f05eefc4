"""Making the low from the high alone: projections, both orders, the xatlas crash, repairs."""


import numpy as np
import pytest
import trimesh
from conftest import angle_deg

from bakery.bake.verify import decode_map, flat_map, texel_frames
from bakery.config import BakeOptions, LowOptions, Order
from bakery.io.imageio import Format
from bakery.low.uv import UVMethod, UVOptions, parameterize, uv_stats
from bakery.mesh import Mesh, load_mesh, save_ply, smooth_vertex_normals
from bakery.pipeline import bake_files
from bakery.scenes import BumpySphere, cube_sphere, heightfield_high, uv_sphere

SURFACE = BumpySphere()


def _bare(m):
    return Mesh(vertices=m.vertices, faces=m.faces, normals=m.normals)


def _tube():
    cyl = trimesh.creation.cylinder(radius=0.5, height=2, sections=48)
    keep = np.abs(cyl.face_normals[:, 2]) < 0.5  # drop the caps: an open tube
    return Mesh(vertices=np.asarray(cyl.vertices), faces=np.asarray(cyl.faces)[keep].astype(np.int64))


def _box():
    b = trimesh.creation.box()
    return Mesh(vertices=np.asarray(b.vertices), faces=np.asarray(b.faces, dtype=np.int64))


@pytest.mark.parametrize("method,shape,charts", [
    (UVMethod.PLANAR, lambda: _bare(heightfield_high(48)), 1),
    (UVMethod.CYLINDRICAL, _tube, 1),
    (UVMethod.SPHERICAL, lambda: _bare(uv_sphere(48, 24)), 1),
    (UVMethod.BOX, _box, 6),
    (UVMethod.XATLAS, _box, None),
])
def test_projection_on_a_shape_it_suits(method, shape, charts):
    mesh = shape()
    out, info = parameterize(mesh, UVOptions(method=method, resolution=512))
    assert info["method"] == method.value
    st = uv_stats(out, resolution=512)
    assert st["flipped_triangles"] == 0 and st["overlapping_texels"] == 0 and st["zero_area_uv_triangles"] == 0
    assert out.uv.min() >= 0 and out.uv.max() <= 1
    assert out.n_faces == mesh.n_faces
    # every triangle keeps its place and its corners (per-face data such as a cage stays valid)
    assert np.array_equal(out.vertices[out.faces], mesh.vertices[mesh.faces])
    if charts is not None:
        assert st["chart_count"] == charts
    if method in (UVMethod.CYLINDRICAL, UVMethod.SPHERICAL):
        # the seam is cut: no triangle spans more than a small part of u, and seam vertices are doubled
        span = np.ptp(out.uv[out.faces][:, :, 0], axis=1)
        assert span.max() < 0.2
        assert len(out.vertices) > len(np.unique(mesh.vertices[np.unique(mesh.faces)], axis=0))


def test_xatlas_crash_falls_back_to_valid_charts():
    """xatlas 0.0.11 segfaults on a perfect icosphere of subdivision 6: the child dies, not bakery."""
    ico = trimesh.creation.icosphere(subdivisions=6)
    v, f = np.asarray(ico.vertices), np.asarray(ico.faces, dtype=np.int64)
    out, info = parameterize(Mesh(vertices=v, faces=f, normals=smooth_vertex_normals(v, f)), UVOptions())
    assert info["fallback_from"] == "xatlas" and "crashed" in info["fallback_reason"]
    st = uv_stats(out, resolution=512)
    assert st["flipped_triangles"] == 0 and st["overlapping_texels"] == 0


def test_overlap_repair_keeps_every_triangle_in_place():
    from bakery.low.uv import make_overlap_free

    mesh = uv_sphere(24, 12)
    uv = mesh.uv.copy()
    folded = mesh.faces[5]  # squash one triangle onto its neighbours' charts
    uv[folded] = uv[mesh.faces[40]]
    bad = Mesh(vertices=mesh.vertices, faces=mesh.faces, normals=mesh.normals, uv=uv)
    out, info = make_overlap_free(bad, UVOptions(resolution=256))
    assert info.get("repack") and uv_stats(out, resolution=256)["overlapping_texels"] == 0
    assert np.array_equal(out.vertices[out.faces], mesh.vertices[mesh.faces])


def test_xatlas_timeout_falls_back():
    ico = trimesh.creation.icosphere(subdivisions=5)
    v = np.asarray(ico.vertices) * (1 + 0.01 * np.random.default_rng(0).normal(size=(len(ico.vertices), 1)))
    f = np.asarray(ico.faces, dtype=np.int64)
    out, info = parameterize(Mesh(vertices=v, faces=f), UVOptions(timeout=0.05))
    assert info["fallback_from"] == "xatlas" and "did not finish" in info["fallback_reason"]
    assert uv_stats(out, resolution=256)["overlapping_texels"] == 0


@pytest.fixture(scope="module")
def bumpy_sphere_ply(tmp_path_factory):
    """A cube sphere (120,000 triangles) displaced by the analytic radius of test_bake_sphere,
    with its analytic normals, as a PLY."""
    d, faces = cube_sphere(100)
    high = SURFACE.mesh(d, faces)
    assert high.n_faces >= 100_000
    path = tmp_path_factory.mktemp("cubesphere") / "high.ply"
    save_ply(path, high)
    return path


def _round_trip_errors(low, normal_map, res):
    """Decode the map with the low's own frames at every texel; the truth is the analytic normal
    where the ray along the low normal meets the analytic surface."""
    fr = texel_frames(low, res, res)
    truth = SURFACE.normal(fr.position + SURFACE.intersect(fr.position, fr.normal)[:, None] * fr.normal)
    return angle_deg(decode_map(fr, normal_map), truth), angle_deg(flat_map(fr), truth)


@pytest.mark.parametrize("order", [Order.SIMPLIFY_FIRST, Order.UV_FIRST])
def test_both_orders_make_a_low_that_bakes_well(bumpy_sphere_ply, tmp_path, order):
    from bakery.conventions import decode_normal
    from bakery.io.imageio import read_image

    out = tmp_path / order.value
    res, faces = 512, 2000
    rep = bake_files(str(bumpy_sphere_ply), None, str(out), BakeOptions(width=res, height=res, format=Format.EXR),
                     low_options=LowOptions(faces=faces, order=order))
    assert abs(rep["counts"]["low_triangles"] - faces) <= 0.1 * faces
    assert {"simplify", "parameterize", "tangents", "raycast"} <= set(rep["timings"])
    u = rep["uv"]
    assert u["flipped_triangles"] == 0 and u["overlapping_texels"] == 0
    assert u["chart_count"] >= 1 and 0.3 < u["utilization"] <= 1
    assert u["simplification_deviation"]["max"] > 0
    if order is Order.UV_FIRST:  # 120k triangles: charts made on a proxy and carried to the high, no fallback
        p = u["parameterization"]
        assert p["method"] == "xatlas" and "fallback_from" not in p
        assert p["charts_from_proxy"]["charts"] > 1 and p["charts_from_proxy"]["proxy_triangles"] < 60_000
    # the written low, as any tool would import it, with the written map
    low = load_mesh(out / "low.obj")
    assert low.n_faces == rep["counts"]["low_triangles"]
    img, _ = read_image(out / "normal.exr")
    n = decode_normal(img)
    baked, flat = _round_trip_errors(low, n / np.linalg.norm(n, axis=2, keepdims=True), res)
    print(f"{order.value}: baked mean {baked.mean():.4f} deg, flat {flat.mean():.4f} deg")
    assert baked.mean() * 3 <= flat.mean()
    # low.glb: same triangles; its TANGENT is what the bake encoded with
    glb = load_mesh(out / "low.glb")
    assert glb.n_faces == low.n_faces
    assert np.allclose(np.sort(glb.uv[glb.faces].reshape(-1, 2), axis=0), np.sort(low.uv[low.faces].reshape(-1, 2), axis=0),
                       atol=1e-6)


def test_repairs_are_counted(tmp_path):
    """Duplicate vertices, zero-area faces and two disconnected parts go through and are counted."""
    a = trimesh.creation.icosphere(3)
    b = trimesh.creation.icosphere(3)
    v = np.vstack([a.vertices, b.vertices + [3, 0, 0]])
    f = np.vstack([a.faces, b.faces + len(a.vertices)])
    # split every vertex per face (duplicates) and add a zero-area face
    tri = v[f].reshape(-1, 3)
    faces = np.arange(len(tri)).reshape(-1, 3)
    tri = np.vstack([tri, [[0, 0, 0], [1, 1, 1], [2, 2, 2]]])
    faces = np.vstack([faces, [len(tri) - 3, len(tri) - 2, len(tri) - 1]])
    path = tmp_path / "messy.ply"
    save_ply(path, Mesh(vertices=tri, faces=faces))
    rep = bake_files(str(path), None, str(tmp_path / "o"), BakeOptions(width=128, height=128),
                     low_options=LowOptions(faces=200))
    r = rep["uv"]["repairs"]
    assert r["merged_vertices"] > 0 and r["dropped_degenerate_faces"] == 1 and r["parts"] == 2
    assert rep["uv"]["overlapping_texels"] == 0


def test_cli_survives_the_xatlas_crash(tmp_path):
    """A low without UVs on which xatlas segfaults: bakery says so and bakes with box charts."""
    from click.testing import CliRunner

    from bakery.mesh import save_obj
    from cli.main import cli

    ico = trimesh.creation.icosphere(subdivisions=6)
    v, f = np.asarray(ico.vertices), np.asarray(ico.faces, dtype=np.int64)
    save_obj(tmp_path / "low.obj", Mesh(vertices=v, faces=f, normals=v / np.linalg.norm(v, axis=1, keepdims=True)))
    d, faces = cube_sphere(40)
    save_ply(tmp_path / "high.ply", SURFACE.mesh(d, faces))
    r = CliRunner().invoke(cli, ["bake", str(tmp_path / "high.ply"), "--low", str(tmp_path / "low.obj"), "-o",
                                 str(tmp_path / "out"), "--res", "256", "--json"])
    assert r.exit_code == 0, r.output
    rep = __import__("json").loads(r.stdout)
    assert any("xatlas failed" in w for w in rep["warnings"])
    assert rep["uv"]["parameterization"]["method"].startswith("box")
    assert rep["uv"]["overlapping_texels"] == 0


def test_shelf_packing_never_overlaps_and_fits():
    from bakery.low.uv import pack_charts

    rng = np.random.default_rng(5)
    n = 300
    # one right triangle per chart, of random size: its box is the chart's box
    sizes = rng.random((n, 2)) * [0.3, 0.2] + 0.01
    tri = np.zeros((n, 3, 2))
    tri[:, 1, 0] = sizes[:, 0]
    tri[:, 2, 1] = sizes[:, 1]
    uv = pack_charts(tri, np.arange(n), padding_uv=0.002)
    assert uv.min() >= 0 and uv.max() <= 1
    lo, hi = uv.min(axis=1), uv.max(axis=1)
    overlap_x = (lo[:, None, 0] < hi[None, :, 0]) & (lo[None, :, 0] < hi[:, None, 0])
    overlap_y = (lo[:, None, 1] < hi[None, :, 1]) & (lo[None, :, 1] < hi[:, None, 1])
    both = overlap_x & overlap_y
    np.fill_diagonal(both, False)
    assert not both.any()
    # relative sizes are kept (one scale for all charts)
    scale = (hi - lo) / sizes
    assert np.allclose(scale, scale[0, 0], rtol=1e-9)


def test_uv_first_low_follows_the_high_better_than_simplify_first(bumpy_sphere_ply, tmp_path):
    """uv-first's advantage (pymeshlab's texture-aware collapse places vertices better): its low's
    own shading error, with a flat map, is several times lower at the same triangle count."""
    flat = {}
    for order in (Order.SIMPLIFY_FIRST, Order.UV_FIRST):
        out = tmp_path / order.value
        bake_files(str(bumpy_sphere_ply), None, str(out), BakeOptions(width=128, height=128, format=Format.EXR),
                   low_options=LowOptions(faces=2000, order=order))
        flat[order] = _round_trip_errors(load_mesh(out / "low.obj"), np.zeros((128, 128, 3)) + [0, 0, 1], 128)[1].mean()
    assert flat[Order.UV_FIRST] * 5 < flat[Order.SIMPLIFY_FIRST]
