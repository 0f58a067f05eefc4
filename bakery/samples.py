"""The built-in sample scene that `bakery demo` writes and bakes."""

from __future__ import annotations

import os

from .errors import OutputError
from .mesh import save_obj, save_ply
from .scenes import displaced_sphere, uv_sphere


def write_demo_scene(folder: str, *, overwrite: bool = False) -> tuple[str, str]:
    """Write high.ply (a noise-displaced sphere, 82k triangles) and low.obj (a UV sphere with
    normals and UVs) into folder; returns their paths."""
    high_path = os.path.join(folder, "high.ply")
    low_path = os.path.join(folder, "low.obj")
    for p in (high_path, low_path):
        if os.path.exists(p) and not overwrite:
            raise OutputError(f"{p} exists (use --overwrite to replace it)")
    os.makedirs(folder, exist_ok=True)
    save_ply(high_path, displaced_sphere())
    save_obj(low_path, uv_sphere())
    return high_path, low_path
