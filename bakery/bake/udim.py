"""UDIM tiles: a low whose UVs leave 0..1 is baked one image per tile it uses.

Tile 1001 + floor(u) + 10 floor(v) covers u in [floor(u), floor(u) + 1), v likewise, u in 0..10
and v >= 0 (the Mari / Substance / Blender convention); its files are ``<map>.<tile>.<ext>``. A
low all of whose triangles lie in 0..1 (their UV centroids: a few that overshoot the square, as
exporters leave them, still count as inside) is one map without tiles.
Each tile's triangles are baked with their UVs moved into 0..1, so a tile's image is, texel for
texel, the bake of that part of the low alone; it is padded and mipped on its own.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from bakery.errors import InputError

_EPS = 1e-3  # UVs this close outside a tile still belong to it (an exporter's overshoot of a border)


@dataclasses.dataclass(frozen=True)
class Tile:
    """One image of a bake: number (1001 ... ; None for a bake without tiles), offset (du, dv)
    subtracted from the UVs, faces (F,) bool the low's triangles in it (None: all)."""

    number: int | None
    offset: tuple
    faces: np.ndarray | None


def tile_number(u_tile: int, v_tile: int) -> int:
    return 1001 + int(u_tile) + 10 * int(v_tile)


def tiles(uv_tri: np.ndarray, mode: str = "auto", what: str = "low mesh") -> list[Tile]:
    """The tiles of a low's triangles' UVs (F, 3, 2); each triangle belongs to the tile of its
    UV centroid.

    mode : "auto" (tiles when some triangle lies in a tile other than 1001: a low that only
    overshoots 0..1 is baked as one map, as without tiles), "on" (tiles always),
    "off" (a triangle outside 0..1 is an error). With tiles, a triangle that reaches past its
    tile's border, and UVs outside the UDIM range, are an InputError naming how many."""
    uv = np.asarray(uv_tri, np.float64)
    lo, hi = uv.min(axis=1), uv.max(axis=1)  # (F, 2)
    t = np.floor(uv.mean(axis=1)).astype(np.int64)
    valid = (t >= 0).all(axis=1) & (t[:, 0] <= 9)
    # one map unless some triangle lies in another tile (UVs below 0 are no tile: an overshoot)
    single = not (valid & (t != 0).any(axis=1)).any()
    if mode == "off" and not single:
        outside = int((valid & (t != 0).any(axis=1)).sum())
        raise InputError(f"{what}: {outside:,} triangles have UVs outside 0..1 (UDIM tiles?): --udim auto bakes a map "
                         "per tile")
    if mode == "off" or (mode == "auto" and single):
        return [Tile(None, (0.0, 0.0), None)]
    bad = ~valid
    if bad.any():
        raise InputError(f"{what}: {int(bad.sum()):,} triangles have UVs outside the UDIM range (u 0..10, v >= 0)")
    straddle = ((lo < t - _EPS) | (hi > t + 1 + _EPS)).any(axis=1)
    if straddle.any():
        raise InputError(f"{what}: {int(straddle.sum()):,} triangles straddle a UDIM tile border (each triangle's "
                         "UVs must lie in one tile)")
    numbers = 1001 + t[:, 0] + 10 * t[:, 1]
    out = []
    for n in np.unique(numbers).tolist():
        sel = numbers == n
        du, dv = (n - 1001) % 10, (n - 1001) // 10
        out.append(Tile(int(n), (float(du), float(dv)), sel))
    return out


def overshoot(uv_tri: np.ndarray) -> int:
    """How many triangles of a one-map low reach past the 0..1 square (their parts outside it
    are not in the map)."""
    uv = np.asarray(uv_tri, np.float64)
    return int(((uv.min(axis=1) < -_EPS) | (uv.max(axis=1) > 1.0 + _EPS)).any(axis=1).sum())


def tiled_path(path: str, number: int | None) -> str:
    """normal.png -> normal.1001.png (unchanged without a tile)."""
    if number is None:
        return path
    base, ext = os.path.splitext(path)
    return f"{base}.{number}{ext}"
