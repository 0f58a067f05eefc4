"""Conventions shared by every stage: UV origin, texel centres, normal-map encoding, distances.

UV (0, 0) is the bottom-left of the image (OBJ / OpenGL / Blender). Texel (row i, column j)
of an H x W image has its centre at u = (j + 0.5) / W, v = 1 - (i + 0.5) / H. glTF stores V
flipped; that is converted at load / save only (``mesh.py``), nowhere else.

Normal maps store c = 0.5 n + 0.5 with +Y (green) up (OpenGL); the DirectX convention
flips green. The bitangent is B = w * cross(N, T) from the interpolated, unnormalized N and T.
"""

from __future__ import annotations

import enum
import re

import numpy as np

from bakery.errors import OptionError


class Convention(enum.Enum):
    """Green-channel convention of a tangent-space normal map."""

    GL = "gl"  # +Y up: OpenGL, Blender, glTF, Unity
    DX = "dx"  # -Y: DirectX, Unreal, 3ds Max


def texel_centers_uv(height: int, width: int, rows: slice | None = None) -> tuple[np.ndarray, np.ndarray]:
    """UV coordinates of texel centres.

    Returns
    -------
    u : (W,) float64
        u of each column centre.
    v : (R,) float64
        v of each row centre (R = height, or the rows of the slice).
    """
    j = np.arange(width, dtype=np.float64)
    i = np.arange(height, dtype=np.float64)[rows if rows is not None else slice(None)]
    return (j + 0.5) / width, 1.0 - (i + 0.5) / height


def uv_to_pixel(uv: np.ndarray, height: int, width: int) -> np.ndarray:
    """Continuous pixel coordinates (x = column, y = row, texel centres at +0.5) of UVs.

    uv : (..., 2) float; returns (..., 2) float64 with x = u W, y = (1 - v) H.
    """
    uv = np.asarray(uv, dtype=np.float64)
    out = np.empty(uv.shape, dtype=np.float64)
    out[..., 0] = uv[..., 0] * width
    out[..., 1] = (1.0 - uv[..., 1]) * height
    return out


def encode_normal(n: np.ndarray, convention: Convention = Convention.GL) -> np.ndarray:
    """Tangent-space unit normals (..., 3) to colours in [0, 1] (float32): c = 0.5 n + 0.5."""
    c = np.multiply(n, 0.5, dtype=np.float32)
    c += 0.5
    if convention is Convention.DX:
        c[..., 1] = 1.0 - c[..., 1]
    return np.clip(c, 0.0, 1.0, out=c)


def decode_normal(c: np.ndarray, convention: Convention = Convention.GL) -> np.ndarray:
    """Colours (..., 3) in [0, 1] to tangent-space vectors (float64, not renormalized)."""
    n = np.asarray(c, dtype=np.float64) * 2.0 - 1.0
    if convention is Convention.DX:
        n[..., 1] = -n[..., 1]
    return n


FLAT_NORMAL = np.array([0.0, 0.0, 1.0])

_DISTANCE = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(%|d)?\s*$")


def parse_distance(text: str | float) -> tuple[float, bool]:
    """Parse a distance option: mesh units (``0.05``), or relative to the high mesh's
    bounding-box diagonal (``2%`` or ``0.02d``).

    Returns (value, relative): value is a fraction of the diagonal when relative.
    """
    if isinstance(text, (int, float)):
        value, relative = float(text), False
    else:
        m = _DISTANCE.match(str(text))
        if not m:
            raise OptionError(f"distance must be a number, 'N%' or 'Nd', got {text!r}")
        value = float(m.group(1))
        relative = m.group(2) is not None
        if m.group(2) == "%":
            value /= 100.0
    if not np.isfinite(value) or value < 0:
        raise OptionError(f"distance must be finite and >= 0, got {text!r}")
    return value, relative


def resolve_distance(spec: tuple[float, bool], diagonal: float) -> float:
    """A parsed distance in mesh units, given the high mesh's bounding-box diagonal."""
    value, relative = spec
    return value * diagonal if relative else value


def describe(convention: Convention) -> dict:
    """The conventions a bake's files follow, for the report and low.glb's extras: what an
    engine or a second tool needs to read the maps the same way."""
    return {
        "tangent_space": "MikkTSpace, per corner (Blender, Unity, Unreal, glTF)",
        "normal_green": "+Y up (OpenGL)" if convention is Convention.GL else "-Y, green flipped (DirectX)",
        "bitangent": "B = sign * cross(N, T), sign = +-1 in the tangent's w",
        "normal_encoding": "color = 0.5 * n + 0.5 (x, y, z in red, green, blue)",
        "uv_origin": "bottom-left, v up (OBJ); glTF stores 1 - v, as its spec requires; texel (0, 0) is the top-left",
        "height": "signed distance from the low to the high along the low normal, mesh units, positive outward",
        "low_glb_normal_texture": "+Y up (OpenGL), as glTF requires, whatever --convention says",
    }
