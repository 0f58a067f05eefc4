"""The built-in sample scene that `bakery demo` writes and bakes."""

from __future__ import annotations

import os

from bakery.errors import OutputError
from bakery.mesh import save_obj, save_ply
from bakery.scenes.analytic import displaced_sphere, uv_sphere


def write_demo_scene(folder: str, *, overwrite: bool = False) -> tuple[str, str, list[str]]:
    """Write high.ply (a noise-displaced sphere, 82k triangles) and low.obj (a UV sphere with
    normals and UVs) into folder. A file already there that holds the same bytes (an earlier
    demo's) is kept; one that differs is an error unless overwrite. Returns the two paths and
    the files this call created (for removal when the demo does not finish)."""
    import filecmp
    import tempfile

    high_path = os.path.join(folder, "high.ply")
    low_path = os.path.join(folder, "low.obj")
    made = [] if os.path.isdir(folder) else [folder]
    os.makedirs(folder, exist_ok=True)
    try:
        with tempfile.TemporaryDirectory(dir=folder, prefix=".bakery-demo-") as tmp:
            fresh = {high_path: os.path.join(tmp, "high.ply"), low_path: os.path.join(tmp, "low.obj")}
            save_ply(fresh[high_path], displaced_sphere())
            save_obj(fresh[low_path], uv_sphere())
            for final, new in fresh.items():
                if os.path.exists(final):
                    if filecmp.cmp(final, new, shallow=False):
                        continue
                    if not overwrite:
                        raise OutputError(f"{final} exists and is not the demo's (use --overwrite to replace it)")
                else:
                    made.append(final)
                os.replace(new, final)
    except BaseException:
        remove_made(made)
        raise
    return high_path, low_path, made


def remove_made(made: list[str]) -> None:
    """Remove what write_demo_scene made (files, then the folder when it made it and it is empty)."""
    for path in reversed(made):
        try:
            os.rmdir(path) if os.path.isdir(path) else os.unlink(path)
        except OSError:
            pass
