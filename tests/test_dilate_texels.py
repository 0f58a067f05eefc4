"""Padding and UV rasterization on small known cases."""

import numpy as np

from bakery.bake.dilate import FillPlan
from bakery.bake.texels import iter_tiles
from bakery.conventions import Convention, decode_normal, encode_normal, parse_distance, texel_centers_uv


def test_padding_reaches_exactly_the_radius():
    img = np.zeros((40, 40, 1), np.float32)
    filled = np.zeros((40, 40), bool)
    filled[18:22, 18:22] = True
    img[filled] = 7.0
    plan = FillPlan(filled, radius=5)
    out, padded = plan.apply(img, -1.0), plan.padded
    assert out[filled].min() == 7.0
    # 5 texels out from the square's edge along a row are padded, the 6th is background
    assert out[20, 22 + 4, 0] == 7.0 and out[20, 22 + 5, 0] == -1.0
    assert out[0, 0, 0] == -1.0
    assert padded.sum() > 0 and not padded[filled].any()


def test_must_fill_holes_are_filled_whatever_the_distance():
    img = np.ones((30, 30, 3), np.float32)
    filled = np.ones((30, 30), bool)
    filled[5:25, 5:25] = False  # a miss hole 20 texels wide
    out = FillPlan(filled, radius=2, must_fill=~filled).apply(img, 0.0)
    assert (out == 1.0).all()


def test_quad_covers_every_texel_once():
    # two triangles sharing the diagonal: every texel centre covered, none twice
    uv = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], float)
    for w, h, k in [(1, 1, 1), (7, 3, 1), (64, 64, 1), (33, 17, 3)]:
        tiles = list(iter_tiles(uv, h, w, supersample=k, max_samples=97))
        texel = np.concatenate([t.texel for t in tiles])
        assert len(texel) == w * h * k * k
        assert np.array_equal(np.bincount(texel, minlength=w * h), np.full(w * h, k * k))
        assert sum(t.overlaps for t in tiles) == 0
        bary = np.concatenate([t.bary for t in tiles])
        assert np.allclose(bary.sum(axis=1), 1.0) and (bary >= 0).all()


def test_texel_centres_and_uv_origin_bottom_left():
    u, v = texel_centers_uv(4, 2)
    assert np.allclose(u, [0.25, 0.75]) and np.allclose(v, [7 / 8, 5 / 8, 3 / 8, 1 / 8])
    # a triangle in the bottom-left UV corner lands in the image's last rows
    uv = np.array([[[0, 0], [0.5, 0], [0, 0.5]]], float)
    tile = next(iter_tiles(uv, 4, 4))
    rows = tile.texel // 4
    assert rows.min() >= 2


def test_overlapping_charts_are_counted_and_lowest_index_wins():
    uv = np.array([[[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [0, 1]]], float)
    tile = next(iter_tiles(uv, 16, 16))
    assert tile.overlaps > 0 and (tile.face == 0).all()


def test_normal_encoding_conventions():
    n = np.array([[0.6, -0.8, 0.0], [0, 0, 1.0]])
    gl = encode_normal(n, Convention.GL)
    dx = encode_normal(n, Convention.DX)
    assert np.allclose(gl[1], [0.5, 0.5, 1.0])
    assert np.allclose(gl[0, 1], 0.1) and np.allclose(dx[0, 1], 0.9)
    assert np.allclose(decode_normal(dx, Convention.DX), n, atol=1e-6)


def test_parse_distance():
    assert parse_distance("2%") == (0.02, True)
    assert parse_distance("0.02d") == (0.02, True)
    assert parse_distance("0.5") == (0.5, False)


def test_runs_match_brute_force_on_random_triangles():
    # random (partly grid-snapped, overlapping, off-image) UV triangles, sizes and supersampling:
    # every sample centre clearly inside some triangle is covered exactly once, by the lowest
    # such triangle (or a lower one whose edge it lies on), with barycentrics that give it back
    rng = np.random.default_rng(0)
    for trial in range(60):
        F = int(rng.integers(1, 10))
        uv = rng.uniform(-0.1, 1.1, size=(F, 3, 2))
        if trial % 3 == 0:
            uv = np.round(uv * 8) / 8  # edges through sample centres
        H, W, K = int(rng.integers(1, 16)), int(rng.integers(1, 16)), int(rng.integers(1, 4))
        tiles = list(iter_tiles(uv, H, W, supersample=K, max_samples=int(rng.integers(20, 400))))
        face = np.concatenate([t.face for t in tiles])
        p = np.einsum("nc,ncd->nd", np.concatenate([t.bary for t in tiles]), uv[face])
        J = np.rint(p[:, 0] * W * K - 0.5).astype(int)
        I = np.rint((1 - p[:, 1]) * H * K - 0.5).astype(int)
        assert np.array_equal(np.concatenate([t.texel for t in tiles]), (I // K) * W + J // K)
        got = np.full((H * K, W * K), -1)
        assert not (np.bincount(I * W * K + J, minlength=H * K * W * K) > 1).any()
        got[I, J] = face
        # brute force: barycentrics of every sample centre in every triangle
        y, x = np.mgrid[0:H * K, 0:W * K]
        x, y = (x + 0.5) / (W * K), 1 - (y + 0.5) / (H * K)
        a, b, c = uv[:, 0], uv[:, 1], uv[:, 2]
        d = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
        dx, dy = x[..., None] - a[:, 0], y[..., None] - a[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            w1 = (dx * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * dy) / d
            w2 = ((b[:, 0] - a[:, 0]) * dy - dx * (b[:, 1] - a[:, 1])) / d
            inside = (np.minimum(np.minimum(w1, w2), 1 - w1 - w2) >= 1e-7) & (d != 0)
        first = np.where(inside.any(axis=2), inside.argmax(axis=2), -1)
        clear = first >= 0
        assert (got[clear] >= 0).all() and (got[clear] <= first[clear]).all()
