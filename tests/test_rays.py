"""The ray caster: the in-place scene build agrees with embreex's own, hits are exact."""

import numpy as np

import bakery.bake.rays as rays
from bakery.scenes import displaced_sphere


def _rays(n, rng):
    o = rng.normal(size=(n, 3)) * 0.3
    d = rng.normal(size=(n, 3))
    return o, d / np.linalg.norm(d, axis=1, keepdims=True)


def test_shared_buffers_build_the_same_scene_as_embreex(monkeypatch):
    mesh = displaced_sphere(subdivisions=4)
    rng = np.random.default_rng(5)
    o, d = _rays(20000, rng)
    fast = rays.RayCaster(mesh.vertices, mesh.faces)
    assert fast.shared  # the installed embreex has the layout the fast path knows
    with monkeypatch.context() as m:
        m.setattr(rays, "_attach_shared", lambda *a: False)
        slow = rays.RayCaster(mesh.vertices, mesh.faces)
    assert not slow.shared
    a = fast.closest_hits(o, d, 2.0, 2.0)
    b = slow.closest_hits(o, d, 2.0, 2.0)
    assert a.hit.mean() > 0.9
    for name in ("hit", "face", "u", "v", "distance"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    fast.close()
    slow.close()


def test_hit_distance_on_a_plane_is_exact():
    v = np.array([[-1, -1, 0.25], [1, -1, 0.25], [1, 1, 0.25], [-1, 1, 0.25]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    caster = rays.RayCaster(v, f)
    xy = np.random.default_rng(1).uniform(-0.9, 0.9, size=(1000, 2))
    o = np.c_[xy, np.zeros(1000)]
    up = np.tile([0.0, 0.0, 1.0], (1000, 1))
    h = caster.closest_hits(o, up, 0.5, 0.5)
    assert h.hit.all()
    np.testing.assert_allclose(h.distance, 0.25, atol=1e-6)
    # from above, the same surface is found looking back along -normal (negative distance)
    h2 = caster.closest_hits(o + [0, 0, 0.5], up, 0.1, 0.5)
    np.testing.assert_allclose(h2.distance, -0.25, atol=1e-6)
    caster.close()


def test_native_scene_casts_what_embreex_casts_with_or_without_its_handle(monkeypatch):
    """The light-map tracer's entry points (kernels.cast_rays: one worker per thread, as the
    tracer casts; rays one at a time and in packets of 16 and of 8), on embreex's own scene and
    on a scene built beside it when embreex's layout is unknown: the same hits as embreex's
    batch call, 5,003 rays (the last packet not full)."""
    import ctypes

    import numba

    from bakery.lightmap.kernels import cast_rays

    def first_hits(nat, o32, d32, t32, lanes):
        prim = np.full(len(o32), -7, np.int32)
        blocked = np.full(len(o32), -7, np.int32)
        workers = numba.get_num_threads()
        entry = (nat.scene, nat.intersect1, nat.occluded1, nat.intersectk, nat.occludedk)
        cast_rays(o32, d32, t32, *entry, False, lanes, prim, workers)
        cast_rays(o32, d32, t32 * np.float32(0.5), *entry, True, lanes, blocked, workers)
        assert set(np.unique(blocked)) <= {0, 1}
        return prim, blocked.astype(bool)

    mesh = displaced_sphere(subdivisions=3)
    o, d = _rays(5003, np.random.default_rng(2))
    ref = rays.RayCaster(mesh.vertices, mesh.faces)
    o32, d32 = ref.to_local(o), d.astype(np.float32)
    t32 = np.full(len(o), 2.0, np.float32)
    want = ref.raw(o32, d32, t32, output=False)[0]
    want_blocked = ref.occluded_local(o32, d32, t32 * 0.5)
    with monkeypatch.context() as m:
        m.setattr(rays, "_attach_shared", lambda *a: False)
        other = rays.RayCaster(mesh.vertices, mesh.faces)
    narrow = rays.RayCaster(mesh.vertices, mesh.faces)  # packets of 8 where the device has 16
    real = rays._lanes
    with monkeypatch.context() as m:
        m.setattr(rays, "_lanes", lambda lib, scene: min(real(lib, scene), 8))
        assert narrow.native().lanes in (0, 8)
    for caster, owned in ((ref, False), (other, True), (narrow, False)):
        nat = caster.native()
        assert (nat.owned is not None) == owned and nat.lanes in (0, 8, 16)
        for lanes in (0, nat.lanes) if nat.lanes else (0,):
            prim, blocked = first_hits(nat, o32, d32, t32, lanes)
            assert (prim >= 0).mean() > 0.5 and blocked.any() and not blocked.all()
            np.testing.assert_array_equal(prim, want)
            np.testing.assert_array_equal(blocked, want_blocked)
    assert isinstance(ref.native().scene, int) and ctypes.sizeof(ctypes.c_void_p) == 8
    ref.close()
    other.close()
    narrow.close()
