"""Making the low: from the high alone (repair, simplify, parameterize, in either order), or UVs
for a given low that has none.

Both return the low and the report's ``uv`` section (what was done, repairs, parameterization).
"""

from __future__ import annotations

import dataclasses

from bakery.config import LowOptions, Order
from bakery.mesh import Mesh, smooth_vertex_normals, with_normals
from bakery.stages import Progress, Timer, no_progress


def uv_options(low_options: LowOptions, resolution: int):
    """The parameterization options a bake at `resolution` texels asks for."""
    from bakery.low.uv import UVMethod, UVOptions

    return UVOptions(method=UVMethod(low_options.uv), resolution=resolution, padding=low_options.chart_padding,
                     texels_per_unit=low_options.texels_per_unit, timeout=low_options.uv_timeout)


def make_low(high: Mesh, low_options: LowOptions, resolution: int, timer: Timer, progress: Progress = no_progress
             ) -> tuple[Mesh, dict]:
    """A game-ready low from the high alone: simplified, with charts and smooth normals."""
    from bakery.low.proxy import DIRECT_LIMIT, carry_charts, proxy_faces
    from bakery.low.simplify import components, repair, simplify_fast, simplify_with_uv, target_faces
    from bakery.low.uv import UVMethod, make_overlap_free, parameterize

    info: dict = {"order": low_options.order.value}
    uvo = uv_options(low_options, resolution)
    progress("simplify", 0, 1)
    with timer.stage("simplify"):
        clean, repairs = repair(high)
        repairs["parts"] = components(clean)
        info["repairs"] = repairs
        target = target_faces(clean.n_faces, low_options.faces, low_options.ratio)
        info["target_faces"] = target
    if low_options.order is Order.SIMPLIFY_FIRST:
        with timer.stage("simplify"):
            low = simplify_fast(clean, target)
        progress("simplify", 1, 1)
        progress("parameterize", 0, 1)
        with timer.stage("parameterize"):
            low, pinfo = parameterize(low, uvo)
        progress("parameterize", 1, 1)
    else:
        progress("parameterize", 0, 1)
        with timer.stage("parameterize"):
            clean = dataclasses.replace(clean, normals=smooth_vertex_normals(clean.vertices, clean.faces))
            if clean.n_faces <= DIRECT_LIMIT or uvo.method is not UVMethod.XATLAS:
                charted, pinfo = parameterize(clean, uvo)
            else:  # xatlas on a proxy, its charts carried to the high (proxy.py)
                proxy, pinfo = parameterize(simplify_fast(clean, proxy_faces(target)), uvo)
                charted, carried = carry_charts(clean, proxy)
                pinfo = dict(pinfo, charts_from_proxy=carried)
        progress("parameterize", 1, 1)
        with timer.stage("simplify"):
            low = simplify_with_uv(charted, target)
        progress("simplify", 1, 1)
        with timer.stage("parameterize"):
            low, pinfo = make_overlap_free(low, uvo, pinfo)
    info["parameterization"] = pinfo
    return dataclasses.replace(low, name="low (generated)"), info


def unwrap_low(low: Mesh, low_options: LowOptions, resolution: int, timer: Timer, progress: Progress = no_progress
               ) -> tuple[Mesh, dict]:
    """UVs for a given low that has none (its normals kept, or smooth ones computed first)."""
    from bakery.low.uv import parameterize

    progress("parameterize", 0, 1)
    with timer.stage("parameterize"):
        low, _ = with_normals(low)
        low, pinfo = parameterize(low, uv_options(low_options, resolution))
    progress("parameterize", 1, 1)
    return low, {"parameterization": pinfo}
