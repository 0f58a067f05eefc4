"""Environment maps made from a scene: the six faces in the layout cube_lookup reads, and a
sphere in a room reflecting its one red wall on that side only."""

from __future__ import annotations

import itertools

import numpy as np
from click.testing import CliRunner

from bakery.bake.mips import srgb_to_linear
from bakery.io.imageio import read_image
from bakery.mesh import Mesh, save_obj
from bakery.preview.envmap import FACE_NAMES, envmap
from bakery.preview.shade import cube_lookup
from bakery.scenes import uv_sphere
from cli.main import cli


def _room(quadrant_colour, half=2.0, ball_radius=0.5):
    """Six inward-facing walls of a cube, each of four quads coloured by quadrant_colour(axis,
    sign, (qb, qc)) (linear), and a sphere part 'ball' at the centre."""
    verts, faces, cols, part = [], [], [], []
    names = ["ball"]
    for axis, sign in itertools.product(range(3), (1, -1)):
        b, c = [k for k in range(3) if k != axis]
        names.append(f"wall_{'pn'[sign < 0]}{'xyz'[axis]}")
        for qb, qc in itertools.product((1, -1), (1, -1)):
            corners = []
            for sb, sc in ((0, 0), (1, 0), (1, 1), (0, 1)):
                p = np.zeros(3)
                p[axis] = sign * half
                p[b] = qb * half * sb
                p[c] = qc * half * sc
                corners.append(p)
            corners = np.array(corners)
            n0 = len(verts)
            verts += list(corners)
            tri = [[n0, n0 + 1, n0 + 2], [n0, n0 + 2, n0 + 3]]
            e = np.cross(corners[1] - corners[0], corners[2] - corners[0])
            if e[axis] * sign > 0:  # face inward
                tri = [t[::-1] for t in tri]
            faces += tri
            cols += [quadrant_colour(axis, sign, (qb, qc))] * 4
            part += [len(names) - 1] * 2
    s = uv_sphere(32, 16, ball_radius)
    n0 = len(verts)
    verts += list(s.vertices)
    faces += list(s.faces + n0)
    cols += [(0.6, 0.6, 0.6)] * len(s.vertices)
    part += [0] * s.n_faces
    return Mesh(vertices=np.array(verts, float), faces=np.array(faces, np.int64), colors=np.array(cols, float),
                part=np.array(part, np.int64), part_names=tuple(names), name="room")


def test_faces_are_in_the_layout_the_lookup_reads():
    """Every wall quadrant seen where the reflection lookup looks for it: no face swapped,
    rotated or mirrored."""
    rng = np.random.default_rng(3)
    palette = {key: tuple(rng.uniform(0.05, 0.95, 3)) for key in itertools.product(range(3), (1, -1),
                                                                                    itertools.product((1, -1), (1, -1)))}
    room = _room(lambda a, s, q: palette[a, s, q])
    faces, info = envmap(room, size=32, exclude="ball", supersample=1)
    assert info["at"] == [0.0, 0.0, 0.0] and info["triangles"] == 48
    lin = [srgb_to_linear(f.astype(np.float64)) for f in faces]
    for (axis, sign, (qb, qc)), colour in palette.items():
        b, c = [k for k in range(3) if k != axis]
        d = np.zeros(3)
        d[axis], d[b], d[c] = sign, 0.5 * qb, 0.5 * qc
        got = cube_lookup(lin, d[None])[0]
        assert np.allclose(got, colour, atol=0.01), (axis, sign, qb, qc)


def test_sphere_in_a_room_reflects_its_red_wall_on_that_side_only(tmp_path):
    red, grey = (0.8, 0.02, 0.02), (0.4, 0.4, 0.4)
    room = _room(lambda a, s, q: red if (a, s) == (0, 1) else grey)
    save_obj(tmp_path / "room.obj", room)
    run = lambda *a: CliRunner().invoke(cli, [str(x) for x in a], catch_exceptions=False)  # noqa: E731
    r = run("envmap", tmp_path / "room.obj", "-o", tmp_path / "env", "--exclude", "ball", "--size", "64")
    assert r.exit_code == 0, r.output
    assert sorted(p.stem for p in (tmp_path / "env").iterdir()) == sorted(FACE_NAMES)
    ball = tmp_path / "ball.obj"
    save_obj(ball, Mesh(vertices=room.vertices, faces=room.faces[room.part == 0], name="ball"))
    r = run("preview", ball, "-o", tmp_path / "b.png", "--size", "128x128", "--env", tmp_path / "env", "--reflect",
            "1", "--eye", "0,0,1.8", "--target", "0,0,0", "--up", "0,1,0")
    assert r.exit_code == 0, r.output
    img, _ = read_image(tmp_path / "b.png")
    redness = img[..., 0] - img[..., 1]
    on_ball = img.sum(axis=2) > 0.3  # the background is near black
    cols = np.arange(128)[None, :].repeat(128, 0)
    right, left = on_ball & (cols > 72), on_ball & (cols < 56)
    assert right.sum() > 300 and left.sum() > 300
    assert (redness[right] > 0.3).mean() > 0.3  # the +X side mirrors the red wall
    assert (redness[left] > 0.1).mean() == 0.0  # the other side mirrors grey walls only
    # errors: a part that is not there, existing faces
    r = run("envmap", tmp_path / "room.obj", "-o", tmp_path / "env2", "--exclude", "teapot")
    assert r.exit_code == 1 and "no part named 'teapot'" in r.stderr
    r = run("envmap", tmp_path / "room.obj", "-o", tmp_path / "env", "--exclude", "ball")
    assert r.exit_code == 1 and "--overwrite" in r.stderr
