import os

import numpy as np
import pytest

DATA = os.path.join(os.path.dirname(__file__), "data")

# a first `bakery demo` with an empty numba cache compiles the preview's loops in a background
# process for later runs; in the suite the previews compile them in-process instead
os.environ.setdefault("BAKERY_NO_WARMUP", "1")


def angle_deg(a, b):
    """Angle in degrees between unit vectors along the last axis."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)))


@pytest.fixture(scope="session")
def high_plane():
    """The analytic height field on a 512 x 512 grid: 524,288 triangles, exact vertex normals."""
    from bakery.scenes import heightfield_high

    return heightfield_high(512)


@pytest.fixture(scope="session")
def box_files(tmp_path_factory):
    """A rounded box's high (high.ply) and a hard-edged cube low (low.obj) in one folder."""
    from bakery.mesh import save_obj, save_ply
    from bakery.scenes import RoundedBox, hard_cube

    d = tmp_path_factory.mktemp("box")
    save_ply(d / "high.ply", RoundedBox().mesh(16, 6))
    save_obj(d / "low.obj", hard_cube())
    return d
