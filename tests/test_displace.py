"""Displacement mapping in the preview: the low tessellated and moved by its baked height has the
high's silhouette, and the compare sheet's error is then the map's own."""

from __future__ import annotations

import numpy as np
import pytest

from bakery.config import BakeOptions, MapKind
from bakery.pipeline import bake_meshes
from bakery.preview.camera import orbit
from bakery.preview.displace import _pattern, auto_segments, displace
from bakery.preview.render import Maps, RenderOptions, compare_sheet, prepare, render
from bakery.scenes import displaced_sphere, uv_sphere

VIEWS = ((30.0, 20.0), (150.0, -10.0), (270.0, 45.0))


@pytest.fixture(scope="module")
def baked():
    high, low = displaced_sphere(5), uv_sphere()
    r = bake_meshes(high, low, BakeOptions(width=512, height=512, maps=frozenset({MapKind.NORMAL, MapKind.HEIGHT})))
    return high, r.low, r


def _iou(a, b):
    return (a & b).sum() / (a | b).sum()


def test_pattern_tiles_the_triangle():
    for n in (1, 2, 5):
        bary, tris = _pattern(n)
        assert len(tris) == n * n and len(bary) == (n + 1) * (n + 2) // 2
        assert np.allclose(bary.sum(axis=1), 1) and (bary >= 0).all()
        # every sub-triangle wound as the triangle is, together covering its area
        p = bary[:, 1:]
        e1, e2 = p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]]
        area = (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) / 2
        assert (area > 0).all() and np.isclose(area.sum(), 0.5)


def test_displaced_silhouette_is_the_highs(baked):
    high, low, r = baked
    n = auto_segments(low, r.height.shape)
    assert n > 4
    shown, info = displace(low, r.height, segments=n)
    assert info["triangles"] == low.n_faces * n * n
    opts = RenderOptions(width=384, height=384)
    for az, el in VIEWS:
        cam = orbit(high.vertices, az, el)
        mh = render(prepare(high), cam, options=opts).mask
        plain = _iou(mh, render(prepare(low), cam, options=opts).mask)
        moved = _iou(mh, render(prepare(shown), cam, options=opts).mask)
        print(f"view {az},{el}: IoU undisplaced {plain:.4f}, displaced {moved:.4f}")
        assert moved >= 0.99 and moved > plain


def test_compare_error_with_displacement_is_at_most_half(baked):
    high, low, r = baked
    shown, _ = displace(low, r.height, segments=auto_segments(low, r.height.shape))
    cam = orbit(high.vertices, 30.0, 20.0)
    opts = RenderOptions(width=320, height=320)
    _, plain = compare_sheet(high, low, Maps(normal=r.normal), cam, opts)
    _, moved = compare_sheet(high, low, Maps(normal=r.normal), cam, opts, mapped=shown)
    print(f"compare mean: undisplaced {plain['angle_deg']['mean']:.3f}, displaced {moved['angle_deg']['mean']:.3f}")
    assert moved["angle_deg"]["mean"] <= 0.5 * plain["angle_deg"]["mean"]
    assert moved["flat"] == plain["flat"]


def test_zero_height_changes_nothing_but_the_tessellation(baked):
    _, low, r = baked
    flat, _ = displace(low, np.zeros_like(r.height), segments=3)
    cam = orbit(low.vertices, 30.0, 20.0)
    opts = RenderOptions(width=128, height=128)
    a = render(prepare(low, Maps(normal=r.normal)), cam, options=opts)
    b = render(prepare(flat, Maps(normal=r.normal)), cam, options=opts)
    # the same surface and the same decoded normals, to interpolation differences
    both = a.mask & b.mask
    assert _iou(a.mask, b.mask) > 0.995
    cos = np.clip((a.normal[both] * b.normal[both]).sum(axis=1), -1, 1)
    assert np.degrees(np.arccos(cos)).mean() < 0.5


def test_preview_cli_displace(tmp_path):
    import json

    from click.testing import CliRunner

    from bakery.mesh import save_obj, save_ply
    from cli.main import cli

    high, low = tmp_path / "high.ply", tmp_path / "low.obj"
    save_ply(high, displaced_sphere(4))
    save_obj(low, uv_sphere(24, 12))
    run = lambda *a: CliRunner().invoke(cli, [str(x) for x in a], catch_exceptions=False)  # noqa: E731
    assert run("bake", high, "--low", low, "-o", tmp_path / "b", "--res", "256", "--quiet").exit_code == 0
    common = ["preview", low, "--normal", tmp_path / "b" / "normal.png", "--high", high, "--compare", "--size", "160x120"]
    r0 = run(*common, "-o", tmp_path / "c0.png")
    r1 = run(*common, "-o", tmp_path / "c1.png", "--displace", tmp_path / "b" / "height.exr", "--tessellate", "6")
    assert r0.exit_code == 0 and r1.exit_code == 0, r0.output + r1.output
    s0, s1 = (json.loads((tmp_path / f"c{i}.json").read_text()) for i in (0, 1))
    assert s1["displacement"]["segments"] == 6
    assert s1["angle_deg"]["mean"] <= 0.5 * s0["angle_deg"]["mean"]
    r = run("preview", low, "-o", tmp_path / "p.png", "--size", "64x48", "--displace", tmp_path / "b" / "height.exr")
    assert r.exit_code == 0, r.output
    assert run("preview", low, "-o", tmp_path / "q.png", "--tessellate", "4").exit_code == 2
    assert run("preview", low, "-o", tmp_path / "q.png", "--displace", tmp_path / "b" / "height.exr",
               "--tessellate", "x").exit_code == 2
