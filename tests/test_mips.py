"""Mip chains with known answers, per kind."""

import numpy as np
import pytest

from bakery.bake.mips import MipKind, build_chain, level_sizes, linear_to_srgb, padding_levels
from bakery.io.imageio import read_mip_levels, write_mipmapped_exr


@pytest.mark.parametrize("shape,count,last_before", [((1, 1), 1, None), ((3, 5), 3, (1, 2)), ((600, 1000), 10, (2, 3)),
                                                     ((4096, 4096), 13, (2, 2))])
def test_level_sizes(shape, count, last_before):
    sizes = level_sizes(*shape)
    assert len(sizes) == count == 1 + int(np.floor(np.log2(max(shape))))
    assert sizes[0] == shape and sizes[-1] == (1, 1)
    for (h0, w0), (h1, w1) in zip(sizes, sizes[1:]):
        assert (h1, w1) == (max(1, h0 // 2), max(1, w0 // 2))
    if last_before:
        assert sizes[-2] == last_before


@pytest.mark.parametrize("kind", list(MipKind))
@pytest.mark.parametrize("shape", [(1, 1), (3, 5), (37, 64)])
def test_constant_maps_stay_constant(kind, shape):
    value = {MipKind.NORMAL: [0.6, 0.0, 0.8], MipKind.COLOR: [0.2, 0.5, 0.9]}.get(kind, [0.37])
    img = np.broadcast_to(np.array(value, np.float32), shape + (len(value),)).copy()
    chain = build_chain(img, None, kind)
    assert len(chain) == len(level_sizes(*shape))
    for lv in chain:
        assert np.allclose(lv.data, value, atol=1e-6)


def test_checkerboard_averages_in_linear_light():
    cb = (np.indices((64, 64)).sum(0) % 2).astype(np.float32)
    img = np.repeat(cb[:, :, None], 3, axis=2)
    chain = build_chain(img, None, MipKind.COLOR)
    grey = linear_to_srgb(0.5)  # 0.7354: half the light, not half the code value
    for lv in chain[1:]:
        assert np.allclose(lv.data, grey, atol=1e-6)
    # heights average arithmetically
    hchain = build_chain(cb[:, :, None], None, MipKind.HEIGHT)
    assert np.allclose(hchain[1].data, 0.5)


def test_odd_sizes_average_exactly():
    """A 3-wide row [a, b, c] to 1 texel is their mean, not a 2-tap sample."""
    img = np.array([[[1.0], [2.0], [6.0]]], np.float32)
    chain = build_chain(img, None, MipKind.HEIGHT)
    assert chain[1].data.shape == (1, 1, 1) and np.isclose(chain[1].data[0, 0, 0], 3.0)


def test_normal_mips_are_unit_and_keep_the_lost_length():
    a = np.array([np.sin(np.radians(30)), 0, np.cos(np.radians(30))])
    b = np.array([-a[0], 0, a[2]])
    cb = (np.indices((32, 32)).sum(0) % 2).astype(bool)
    img = np.where(cb[:, :, None], a, b).astype(np.float32)
    chain = build_chain(img, None, MipKind.NORMAL, normal_variance=True)
    for lv in chain:
        assert np.allclose(np.linalg.norm(lv.data, axis=2), 1.0, atol=1e-6)
    assert np.allclose(chain[0].length, 1.0)
    assert np.allclose(chain[1].data, [0, 0, 1], atol=1e-6)
    assert np.allclose(chain[1].length, np.cos(np.radians(30)), atol=1e-6)  # |mean n| of +-30 degrees


@pytest.mark.parametrize("kind", list(MipKind))
def test_background_never_bleeds_into_charts(kind):
    H, W = 100, 160
    yy, xx = np.mgrid[0:H, 0:W]
    chart = (yy - 50) ** 2 + (xx - 70) ** 2 < 30 ** 2
    value = {MipKind.NORMAL: [0.0, 0.6, 0.8], MipKind.COLOR: [0.9, 0.1, 0.3]}.get(kind, [0.25])
    bg = {MipKind.NORMAL: [1.0, 0.0, 0.0], MipKind.COLOR: [0.0, 1.0, 0.0]}.get(kind, [-7.0])
    img = np.where(chart[:, :, None], value, bg).astype(np.float32)
    for lv in build_chain(img, chart, kind, padding=2):
        inside = lv.coverage > 0
        assert inside.any()
        assert np.allclose(lv.data[inside], value, atol=1e-6)
        assert np.isfinite(lv.data).all()


def test_mipmapped_exr_round_trip(tmp_path):
    img = np.random.default_rng(0).random((37, 20, 3)).astype(np.float32)
    chain = build_chain(img, None, MipKind.HEIGHT)
    write_mipmapped_exr(tmp_path / "m.exr", [lv.data for lv in chain], bits="float")
    levels = read_mip_levels(tmp_path / "m.exr")
    assert [lv.shape[:2] for lv in levels] == level_sizes(37, 20)
    assert all(np.allclose(a, b.data, atol=1e-6) for a, b in zip(levels, chain))


def test_padding_levels():
    assert padding_levels(16) == 5 and padding_levels(1) == 1 and padding_levels(0) == 0


def test_direct_halving_equals_the_sparse_box_filter():
    """downsample's halving and identity steps, done without the sparse matrices, give the
    sparse product's values to the bit (signed zeros, partial and full coverage)."""
    from bakery.bake import mips

    rng = np.random.default_rng(0)
    for H, W in ((64, 64), (32, 8), (7, 9), (6, 1), (1, 6), (2, 2), (33, 64)):
        x = rng.normal(size=(H, W, 3))
        x[rng.random((H, W)) < 0.1] = -0.0
        for wgt in ((rng.random((H, W)) < 0.8).astype(float), np.ones((H, W))):
            for h, w in mips.level_sizes(H, W)[1:3]:
                Ry, Rx = mips._box_matrix(H, h), mips._box_matrix(W, w)
                t = (Ry @ (x * wgt[:, :, None]).reshape(H, W * 3)).reshape(h, W, 3)
                num = (Rx @ t.transpose(1, 0, 2).reshape(W, h * 3)).reshape(w, h, 3).transpose(1, 0, 2)
                den = (Rx @ (Ry @ wgt).T).T
                ref = np.where(den[:, :, None] > 1e-12, num / np.where(den > 1e-12, den, 1.0)[:, :, None], 0.0)
                out, cov = mips.downsample(x, wgt, (h, w))
                assert np.array_equal(out, ref) and np.array_equal(cov, den)
                assert np.array_equal(np.signbit(out), np.signbit(ref))
