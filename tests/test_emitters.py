"""The emitter sampling of the light-map tracer (bakery.lightmap.emitters, kernels.emitter_sample):
the density it reports is the one emitter_pdf gives the same point (what multiple importance
sampling weighs the bounce against), near triangles (sampled over their solid angle) and far
ones (by area) alike; and 1 / density averages to the solid angle the emitters cover: no
direction is missed or counted twice."""

import numpy as np
import pytest
from numba import njit

from bakery.lightmap import kernels as K
from bakery.lightmap.emitters import EmitterSet


def _emitters(two_sided=False):
    """A unit quad (two triangles) in the plane y = 1 facing down, and a small triangle far off
    to the side facing down too."""
    v = np.array([[0, 1, 0], [1, 1, 0], [1, 1, 1], [0, 1, 1], [5, 1.5, 0], [5.2, 1.5, 0], [5, 1.5, 0.2]], float)
    f = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    area = np.linalg.norm(fn, axis=1) / 2
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    fn[fn[:, 1] > 0] *= -1  # facing down
    return EmitterSet(v, f, fn, area, np.arange(3), np.array([1.0, 1.0, 2.0]), np.full(3, two_sided))


@njit(cache=True)
def _draw(em, x, n, m, seed):
    """m samples from x (normal n): (rows, their reported densities, emitter_pdf's, the
    cosines at x)."""
    W = np.empty((1, 64))
    rows = np.empty(m, np.int64)
    p = np.zeros(m)
    q = np.zeros(m)
    c = np.zeros(m)
    for s in range(m):
        u0, u1, u2 = K.hash3(seed, s, 0), K.hash3(seed, s, 1), K.hash3(seed, s, 2)
        row, w0, w1, w2, dist, g0, g1, g2, pdf = K.emitter_sample(em, W, 0, x[0], x[1], x[2], n[0], n[1], n[2], u0,
                                                                   u1, u2)
        rows[s] = row
        if row >= 0:
            p[s] = pdf
            q[s] = K.emitter_pdf(em, W, 0, x[0], x[1], x[2], n[0], n[1], n[2], row, w0, w1, w2, dist)
            c[s] = w0 * n[0] + w1 * n[1] + w2 * n[2]
    return rows, p, q, c


def _solid(tri, x):
    """The solid angle of triangle tri (3, 3) seen from x (Van Oosterom and Strackee 1983)."""
    a, b, c = tri - x
    la, lb, lc = np.linalg.norm(a), np.linalg.norm(b), np.linalg.norm(c)
    num = abs(np.dot(a, np.cross(b, c)))
    den = la * lb * lc + np.dot(a, b) * lc + np.dot(a, c) * lb + np.dot(b, c) * la
    return 2.0 * np.arctan2(num, den)


@pytest.mark.parametrize("height", [0.02, 0.3, 0.9, 3.0])
def test_density_matches_emitter_pdf_and_inverse_density_averages_to_the_solid_angle(height):
    """From under the quad at heights that make it near (sampled over its solid angle) and far
    (by area): every sample's density equals emitter_pdf's to 1e-9, and the mean of 1 / density
    is the quad's and the small triangle's solid angles within 1 % (the triangle is far from
    every point, so some of these mix both ways)."""
    es = _emitters()
    em = es.kernel_tuple()
    x = np.array([0.3, 1.0 - height, 0.6])
    n = np.array([0.0, 1.0, 0.0])
    m = 200_000
    rows, p, q, _ = _draw(em, x, n, m, 7)
    ok = rows >= 0
    assert ok.mean() > 0.99
    assert np.allclose(p[ok], q[ok], rtol=1e-9, atol=0), np.abs(p[ok] / q[ok] - 1).max()
    quad = es.row[0]
    assert (es.edge2[quad] > (1.0 - x[1]) ** 2) == (height < np.sqrt(2))  # near: over its solid angle
    exact = sum(_solid(es.tri[t], x) for t in range(3))  # rows in any order
    est = np.where(ok, 1.0 / np.where(ok, p, 1.0), 0.0).mean()
    assert abs(est / exact - 1) < 0.01, (est, exact)


@pytest.mark.parametrize("two_sided", [False, True])
def test_an_emitter_x_is_behind_or_below_the_horizon_of_adds_nothing(two_sided):
    """Above the quad, under the small triangle (both face down): single-sided, only the
    triangle is drawn (x is behind the quad); two-sided, the quad may be drawn too, but only
    below x's horizon, where it is thrown away. Either way the directions above the horizon
    have emitter_pdf's density and cover the triangle's solid angle."""
    x = np.array([0.5, 1.4, 0.5])
    up = np.array([0.0, 1.0, 0.0])
    es = _emitters(two_sided)
    rows, p, q, cos = _draw(es.kernel_tuple(), x, up, 100_000, 3)
    ok = rows >= 0
    assert np.allclose(p[ok], q[ok], rtol=1e-9, atol=0)
    above = ok & (cos > 0)
    assert set(es.faces[rows[above]]) == {2}
    if not two_sided:
        assert (es.faces[rows[ok]] == 2).all()
    est = np.where(above, 1.0 / np.where(ok, p, 1.0), 0.0).mean()
    assert abs(est / _solid(es.tri[es.row[2]], x) - 1) < 0.01, (est, _solid(es.tri[es.row[2]], x))


@njit(cache=True)
def _trig(t, y, x):
    sc = np.empty((len(t), 2))
    for i in range(len(t)):
        sc[i, 0], sc[i, 1] = K.sincos_turns(t[i])
    at = np.empty(len(y))
    for i in range(len(y)):
        at[i] = K.atan2_upper(y[i], x[i])
    return sc, at


def test_the_kernels_branch_free_sine_cosine_and_arc_tangent_match_libm():
    """sincos_turns (the bounce's and Arvo's angles) to 2e-10 over [0, 1]; atan2_upper (the
    emitters' solid angles) to 3e-13 over 60 decades of both arguments, and at atan2(0, +-0),
    (y, 0), (0, x) exactly as libm."""
    rng = np.random.default_rng(3)
    t = np.r_[np.linspace(0, 1, 100_001), rng.random(100_000)]
    y = np.abs(rng.normal(size=200_000)) * 10.0 ** rng.uniform(-30, 30, 200_000)
    x = rng.normal(size=200_000) * 10.0 ** rng.uniform(-30, 30, 200_000)
    edge_y = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 1e-300, 1e300])
    edge_x = np.array([0.0, -0.0, 0.0, 1.0, -1.0, -1e300, 1e-300])
    sc, at = _trig(t, np.r_[y, edge_y], np.r_[x, edge_x])
    assert np.abs(sc[:, 0] - np.sin(2 * np.pi * t)).max() < 2e-10
    assert np.abs(sc[:, 1] - np.cos(2 * np.pi * t)).max() < 2e-10
    assert np.abs(at[:len(y)] - np.arctan2(y, x)).max() < 3e-13
    assert np.array_equal(at[len(y):], np.arctan2(edge_y, edge_x))


@njit(cache=True)
def _draw_both(em, X, Nrm, seq, seed):
    """For each point number seq[s] (rows of X, Nrm), a sample by emitter_sample and one by
    emitter_sample_kept from the same numbers: (m, 9) each."""
    W = np.empty((1, max(em.size, len(em.start) - 1)))
    cache = K.new_cache(em, False)
    EX = np.empty((1, 1))
    a = np.empty((len(seq), 9))
    b = np.empty((len(seq), 9))
    for s in range(len(seq)):
        i = seq[s]
        x, n = X[i], Nrm[i]
        u0, u1, u2 = K.hash3(seed, s, 0), K.hash3(seed, s, 1), K.hash3(seed, s, 2)
        row, w0, w1, w2, dist, g0, g1, g2, pdf = K.emitter_sample(em, W, 0, x[0], x[1], x[2], n[0], n[1], n[2],
                                                                   u0, u1, u2)
        a[s] = float(row), w0, w1, w2, dist, g0, g1, g2, pdf
        row, w0, w1, w2, dist, g0, g1, g2, pdf = K.emitter_sample_kept(em, x[0], x[1], x[2], n[0], n[1], n[2], u0,
                                                                        u1, u2, cache, i + 1, False, EX, 0)
        b[s] = float(row), w0, w1, w2, dist, g0, g1, g2, pdf
    return a, b


def _many(n, walls):
    """An n x n grid of quads (2 n^2 triangles) in the plane y = 1 facing down, and with walls
    a grid of the same on the planes x = 0 and z = 0 facing in (more clusters, of other
    facings)."""
    s = np.linspace(0.0, 1.0, n + 1)
    A, B = np.meshgrid(s, s, indexing="ij")
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    q = (i * (n + 1) + j).ravel()
    quads = np.concatenate([np.stack([q, q + n + 1, q + n + 2], 1), np.stack([q, q + n + 2, q + 1], 1)])
    planes = [np.stack([A.ravel(), np.ones(A.size), B.ravel()], 1)]
    if walls:
        planes += [np.stack([np.zeros(A.size), A.ravel(), B.ravel()], 1),
                   np.stack([A.ravel(), B.ravel(), np.zeros(A.size)], 1)]
    v = np.concatenate(planes)
    f = np.concatenate([quads + k * A.size for k in range(len(planes))])
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    area = np.linalg.norm(fn, axis=1) / 2
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    inward = np.repeat(np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])[:len(planes)], len(quads), 0)
    fn *= np.where(np.einsum("ij,ij->i", fn, inward) < 0, -1.0, 1.0)[:, None]
    lum = 1.0 + (np.arange(len(f)) % 7) / 7.0
    return EmitterSet(v, f, fn, area, np.arange(len(f)), lum, np.zeros(len(f), bool))


@pytest.mark.parametrize("kind", ["one cluster", "clusters", "coarse"])
def test_samples_kept_for_a_point_are_the_samples_made_afresh(kind):
    """emitter_sample_kept (the first vertex: a point's paths one after another, what depends
    on the point alone kept between them) gives emitter_sample's samples to the bit, the
    points coming back in any order: one cluster (the quad and the far triangle), several
    clusters of other facings (3 x 32 triangles), chosen by power among many (2 x 32^2)."""
    es = {"one cluster": _emitters, "clusters": lambda: _many(4, True), "coarse": lambda: _many(32, False)}[kind]()
    assert (es.n_clusters > 1) == (kind != "one cluster") and es.coarse == (kind == "coarse")
    em = es.kernel_tuple()
    rng = np.random.default_rng(5)
    X = rng.uniform(0.05, 0.95, (6, 3))
    X[0] = (0.5, 0.99, 0.5)  # near the grid: over solid angles
    Nrm = rng.normal(size=(6, 3))
    Nrm /= np.linalg.norm(Nrm, axis=1, keepdims=True)
    seq = np.r_[np.repeat(np.arange(6), 40), rng.integers(0, 6, 400)].astype(np.int64)
    a, b = _draw_both(em, X, Nrm, seq, 11)
    assert (a[:, 0] >= 0).mean() > 0.2
    assert np.array_equal(a, b)


@njit(cache=True)
def _rows_both(em, X, Nrm, U):
    """Each point's emitter row and probability by emitter_row one point at a time, and by
    emitter_rows across all the points (the later vertices' pass)."""
    n = len(X)
    one = np.empty((n, 2))
    W = np.empty((1, 64))
    for q in range(n):
        one[q, 0], one[q, 1] = K.emitter_row(em, W, 0, X[q, 0], X[q, 1], X[q, 2], Nrm[q, 0], Nrm[q, 1], Nrm[q, 2],
                                             U[q])
    PX = np.zeros((K._LANE_ROWS, n))
    PX[:3] = X.T
    PX[3:6] = Nrm.T
    PX[6] = U
    WL = np.full((max(len(em.start) - 1, em.k), n), np.nan)
    K.emitter_rows(em, PX, WL, W, n)
    return one, np.stack((PX[8], PX[7]), 1)


@pytest.mark.parametrize("kind", ["one cluster", "clusters", "coarse"])
def test_rows_chosen_across_points_are_the_rows_chosen_one_at_a_time(kind):
    """emitter_rows (the weights of an emitter row or cluster from a task's paths at once,
    without branches) gives emitter_row's rows exactly and its probabilities to 1e-14, points
    behind, beside, below and under the emitters (some seeing none) of one cluster, several,
    and many chosen by power, the point count not a multiple of the processor's lanes."""
    es = {"one cluster": _emitters, "clusters": lambda: _many(4, True), "coarse": lambda: _many(32, False)}[kind]()
    em = es.kernel_tuple()
    rng = np.random.default_rng(9)
    n = 1001
    X = rng.uniform(-0.5, 1.5, (n, 3))
    X[:50, 1] = 1.0  # in the emitters' plane
    Nrm = rng.normal(size=(n, 3))
    Nrm /= np.linalg.norm(Nrm, axis=1, keepdims=True)
    one, many = _rows_both(em, X, Nrm, rng.random(n))
    assert 0.1 < (one[:, 0] >= 0).mean() < 1.0
    assert np.array_equal(one[:, 0], many[:, 0])
    assert np.allclose(one[:, 1], many[:, 1], rtol=1e-14, atol=0)
    assert np.all(np.isfinite(many))


@njit(cache=True)
def _lamberts(em, X, Nrm):
    """(points, k) each emitter row's lambert from each point."""
    out = np.empty((len(X), em.k))
    for i in range(len(X)):
        for t in range(em.k):
            out[i, t] = K.lambert(em, t, X[i, 0], X[i, 1], X[i, 2], Nrm[i, 0], Nrm[i, 1], Nrm[i, 2])
    return out


def _cosine_integral(x, n, cells=1000):
    """The integral of cos+ at x (normal n) over the square [0, 1]^2 in the plane y = 1 (facing
    down), by the midpoint rule on cells^2 cells: cos_x+ cos_y / r^2 dA."""
    s = (np.arange(cells) + 0.5) / cells
    A, B = np.meshgrid(s, s, indexing="ij")
    d = np.stack([A - x[0], np.ones_like(A) - x[1], B - x[2]], -1)
    r2 = np.einsum("...k,...k", d, d)
    cos_x = np.maximum(d @ n, 0.0) / np.sqrt(r2)
    cos_y = d[..., 1] / np.sqrt(r2)
    return float((cos_x * cos_y / r2).sum() / cells ** 2)


@pytest.mark.parametrize("n", [1, 3, 8])
def test_lambert_gives_each_triangle_its_share_of_pi_times_the_form_factor(n):
    """Lambert's formula per emitter triangle (kernels.lambert, the exact weights of a texel's
    first vertex): over an n x n grid of quads (2 n^2 triangles) the rows add up to pi x the
    point-to-square form factor to 1e-9 from points facing it at heights 0.01-3, off its edge
    too; from points whose horizon cuts the square (normals tilted 30-80 degrees) to the
    integral of the cosine by a midpoint rule on 10^6 cells (5e-5); from behind the grid (its
    back), nothing."""
    from bakery.scenes.rooms import plate_form_factor

    em = _many(n, False).kernel_tuple()
    rng = np.random.default_rng(n)
    h = np.r_[0.01, 0.1, 0.5, 3.0, rng.uniform(0.02, 2.0, 6)]
    px, pz = rng.uniform(-0.5, 1.5, len(h)), rng.uniform(-0.5, 1.5, len(h))
    X = np.stack([px, 1.0 - h, pz], 1)
    up = np.tile([0.0, 1.0, 0.0], (len(h), 1))
    got = _lamberts(em, X, up).sum(axis=1)
    want = np.pi * plate_form_factor(px, pz, h)
    assert np.allclose(got, want, rtol=1e-9, atol=0), np.abs(got / want - 1).max()
    tilt = np.radians([30, 55, 80])
    Xt = np.tile([0.4, 0.6, 0.45], (3, 1))
    Nt = np.stack([np.sin(tilt), np.cos(tilt), np.zeros(3)], 1)
    got = _lamberts(em, Xt, Nt).sum(axis=1)
    want = np.array([_cosine_integral(Xt[i], Nt[i]) for i in range(3)])
    assert np.allclose(got, want, rtol=5e-5, atol=0), np.abs(got / want - 1).max()
    assert not _lamberts(em, np.array([[0.5, 1.2, 0.5]]), np.array([[0.0, -1.0, 0.0]])).any()


@njit(cache=True)
def _draw_exact(em, x, n, m, seed, floor=K.EXACT_FLOOR):
    """m samples from x (normal n) by emitter_sample_kept with exact weights (exact_weights from x,
    `floor` of the choice spread evenly): (rows, densities, exact_pdf's, cosines at x)."""
    EX = np.empty((1, em.k + 1))
    K.exact_weights(em, x[0], x[1], x[2], n[0], n[1], n[2], EX, 0, floor)
    cache = K.new_cache(em, True)
    rows = np.empty(m, np.int64)
    p = np.zeros(m)
    q = np.zeros(m)
    c = np.zeros(m)
    for s in range(m):
        u0, u1, u2 = K.hash3(seed, s, 0), K.hash3(seed, s, 1), K.hash3(seed, s, 2)
        row, w0, w1, w2, dist, g0, g1, g2, pdf = K.emitter_sample_kept(em, x[0], x[1], x[2], n[0], n[1], n[2], u0,
                                                                        u1, u2, cache, 1, True, EX, 0)
        rows[s] = row
        if row >= 0:
            p[s] = pdf
            q[s] = K.exact_pdf(em, x[0], x[1], x[2], n[0], n[1], n[2], row, w0, w1, w2, dist, EX, 0, cache, 1)
            c[s] = w0 * n[0] + w1 * n[1] + w2 * n[2]
    return rows, p, q, c


@pytest.mark.parametrize("height", [0.02, 0.1, 0.5])
def test_exact_weights_sample_the_irradiance_without_bias_and_with_less_noise(height):
    """Under a 4 x 4 grid of quads (32 triangles, radiances 1-2) at heights 0.02-0.5: the
    samples' densities are exact_pdf's (the direction mapped back to its numbers) to 3e-5 (the
    direction's float32 square roots) where emitter_sample's are emitter_pdf's to 1e-9; cos /
    density averages to the irradiance (the rows' radiance x lambert) within 0.5 %; and its
    spread is at most 0.6 of emitter_sample's (the clusters' bounds and the triangles'
    estimated weights, uniform over the solid angle)."""
    es = _many(4, False)
    em = es.kernel_tuple()
    x = np.array([0.37, 1.0 - height, 0.52])
    n = np.array([0.0, 1.0, 0.0])
    E = float((es.radiance * _lamberts(em, x[None], n[None])[0]).sum())
    m = 100_000
    est = {}
    for name, draw in (("exact", _draw_exact), ("estimated", _draw)):
        rows, p, q, cos = draw(em, x, n, m, 9)
        ok = rows >= 0
        rtol = 3e-5 if name == "exact" else 1e-9
        assert np.allclose(p[ok], q[ok], rtol=rtol, atol=0), np.abs(p[ok] / q[ok] - 1).max()
        lum = np.where(ok, es.radiance[np.maximum(rows, 0)], 0.0)
        est[name] = np.where(ok & (cos > 0), lum * cos / np.where(ok, p, 1.0), 0.0)
    assert abs(est["exact"].mean() / E - 1) < 0.005, (est["exact"].mean(), E)
    assert abs(est["estimated"].mean() / E - 1) < 0.01, (est["estimated"].mean(), E)
    ratio = est["exact"].std() / est["estimated"].std()
    assert ratio < 0.6, ratio


def test_exact_weights_from_the_point_itself_skip_what_it_cannot_see():
    """With the point its own reference (floor 0): under the 4 x 4 grid with the normal tilted
    70 degrees, the rows wholly below its horizon are never drawn, the others are by their
    exact shares (the densities exact_pdf's) and cos / density averages to the irradiance within
    0.5 %; from behind the grid no row is drawn and a bounce that found one has density 0."""
    es = _many(4, False)
    em = es.kernel_tuple()
    x = np.array([0.3, 0.9, 0.5])
    t = np.radians(70.0)
    n = np.array([-np.sin(t), np.cos(t), 0.0])
    lam = _lamberts(em, x[None], n[None])[0]
    assert (lam == 0).sum() >= 4 and (lam > 0).sum() >= 4
    E = float((es.radiance * lam).sum())
    rows, p, q, cos = _draw_exact(em, x, n, 100_000, 3, 0.0)
    assert (rows >= 0).all() and not np.isin(rows, np.flatnonzero(lam == 0)).any()
    assert np.allclose(p, q, rtol=3e-5, atol=0), np.abs(p / q - 1).max()
    share = np.bincount(rows, minlength=em.k) / len(rows)
    want = es.radiance * lam / E
    assert np.abs(share - want).max() < 0.01, np.abs(share - want).max()
    est = np.where(cos > 0, es.radiance[rows] * cos / p, 0.0)
    assert abs(est.mean() / E - 1) < 0.005, (est.mean(), E)
    behind = np.array([0.5, 1.3, 0.5])
    up = np.array([0.0, 1.0, 0.0])
    rows, p, q, cos = _draw_exact(em, behind, up, 1000, 3, 0.0)
    assert (rows == -1).all()
    EX = np.empty((1, em.k + 1))
    K.exact_weights(em, *behind, *up, EX, 0, 0.0)
    assert not EX.any()
    pdf = K.exact_pdf.py_func(em, *behind, *up, 0, 0.0, 1.0, 0.0, 1.0, EX, 0, K.new_cache(em, True), 1)
    assert pdf == 0.0


@njit(cache=True)
def _round_trip(T, x, U):
    """For triangles T (m, 3, 3) seen from x: sample_spherical at numbers U (m, 2), then
    _unwarp of the direction: (m, 2)."""
    out = np.empty_like(U)
    for i in range(len(T)):
        a = T[i, 0] - x
        b = T[i, 1] - x
        c = T[i, 2] - x
        a, b, c = a / np.sqrt((a * a).sum()), b / np.sqrt((b * b).sum()), c / np.sqrt((c * c).sum())
        det = abs(a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                  + a[2] * (b[0] * c[1] - b[1] * c[0]))
        den = 1.0 + (a * b).sum() + (b * c).sum() + (c * a).sum()
        om = 2.0 * np.arctan2(det, den)
        d0, d1, d2 = K.sample_spherical(a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2], om, det, U[i, 0],
                                        U[i, 1])
        out[i, 0], out[i, 1] = K._unwarp(a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2], om, d0, d1, d2)
    return out


def test_unwarp_finds_the_numbers_sample_spherical_took_and_the_warp_its_density():
    """_unwarp inverts Arvo's mapping (the first bounce's density for a direction the texel's
    emitter sample could have taken, warped): over random triangles from 0.002 to 2 sr, the
    numbers back to 1e-7 (median), 2e-5 (99.9 %), 2e-4 at worst (a sub-triangle as thin as the
    direction's float32 square roots are precise, u1 near 0). _warp's density integrates
    to 1 over [0, 1]^2 and is the density of the numbers it makes (a histogram, within 5 sigma)."""
    rng = np.random.default_rng(4)
    m = 20_000
    x = np.zeros(3)
    centre = rng.normal(size=(m, 1, 3))
    centre /= np.linalg.norm(centre, axis=2, keepdims=True)
    T = centre * rng.uniform(1.0, 3.0, (m, 1, 1)) + rng.normal(size=(m, 3, 3)) * rng.uniform(0.05, 1.0, (m, 1, 1))
    om = np.array([_solid(t, x) for t in T])
    T = T[(om > 2e-3) & (om < 2.0)]  # the kernel samples by area below SOLID_MIN (1e-3 sr)
    U = rng.random((len(T), 2))
    back = _round_trip(T, x, U)
    err = np.abs(back - U).max(axis=1)
    assert len(T) > 5000 and np.median(err) < 1e-7 and np.quantile(err, 0.999) < 2e-5 and err.max() < 2e-4
    ca, cb, cc = 0.9, 0.05, 0.4
    g = (np.arange(200) + 0.5) / 200
    V1, V2 = np.meshgrid(g, g, indexing="ij")
    dens = np.array([[K._bilinear(a, b, ca, cb, cc) for b in g] for a in g])
    assert abs(dens.mean() - 1) < 1e-9
    W = np.array([K._warp(u1, u2, ca, cb, cc) for u1, u2 in rng.random((200_000, 2))])
    hist, _, _ = np.histogram2d(W[:, 0], W[:, 1], bins=8, range=[[0, 1], [0, 1]])
    c = (np.arange(8) + 0.5) / 8
    want = np.array([[K._bilinear(a, b, ca, cb, cc) for b in c] for a in c]) * 200_000 / 64
    assert (np.abs(hist - want) < 5 * np.sqrt(want)).all(), np.abs(hist - want) / np.sqrt(want)
    assert np.allclose(W[:, 2], [K._bilinear(a, b, ca, cb, cc) for a, b in W[:, :2]])
