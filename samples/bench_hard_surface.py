#!/usr/bin/env python3
"""Hard-surface assets: hard edges (smooth vs low ray normals), cages and matched parts, measured
on analytic scenes; prints the manual's tables (docs/) and writes its pictures (docs/figures/).

1. Hard edges: a rounded box (half-size 1, edge radius 0.2, 307,200 triangles, exact normals)
   over a 12-triangle cube with hard edges (one chart per face), --front 0.1 --rear 0.3, 1024^2.
   - texel error of each bake against the analytic smooth-projection bake (each texel's smooth
     ray intersected with the exact rounded box), and the seam: how much more the decoded
     normal jumps across the cube's edges than the truth does;
   - render error: the angle between the high's and the mapped low's shading normals, rendered by
     bakery's rasterizer from the 8 corner views (octant diagonals), the 12 edge views (each
     edge's bisector raised 20 degrees) and, for contrast, the 6 face-on views, for the analytic
     bake, the default bake (smooth), --ray-normals low and a flat map.
2. Cage: the cube pushed out 0.1 along its smooth normals as a cage against --front 0.1.
3. Parts: two parts (B hovering 0.02 above A's top, A's high inset 0.15), --front 0.3 --rear
   0.3: the matched bake and the unmatched one against each part baked alone.

Run by hand: python samples/bench_hard_surface.py [--res 1024] [--no-figures]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

from bakery.bake.verify import angle_deg

HERE = os.path.dirname(os.path.abspath(__file__))
FIGURES = os.path.join(HERE, "..", "docs", "figures")




def view_directions():
    """{set name: [unit view directions from the target to the eye]}."""
    corners = [np.array([sx, sy, sz]) / np.sqrt(3) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    edges = []
    for k in range(3):  # edges along axis k: the other two axes' signs; raised toward +k
        i, j = (k + 1) % 3, (k + 2) % 3
        for si in (-1, 1):
            for sj in (-1, 1):
                b = np.zeros(3)
                b[i], b[j] = si, sj
                lift = np.zeros(3)
                lift[k] = 1.0
                edges.append(np.cos(np.radians(20)) * b / np.sqrt(2) + np.sin(np.radians(20)) * lift)
    faces = [s * np.eye(3)[k] for k in range(3) for s in (-1, 1)]
    return {"corner": corners, "edge": edges, "face-on": faces}


def analytic_map(box, low, res, padding=16):
    """The smooth-projection bake done analytically, as a padded map: (map (res, res, 3), the
    projection at the texels)."""
    from bakery.bake import encode as enc
    from bakery.bake.dilate import FillPlan
    from bakery.bake.verify import smooth_projection

    p = smooth_projection(low, box, res, res)
    fr = p.frames
    c, _ = enc.tangent_space(p.normal.T, fr.normal_raw.T, fr.tangent.T, fr.sign)
    img = np.zeros((res * res, 3), np.float32)
    img[:] = (0.0, 0.0, 1.0)
    img[fr.texel] = c.T
    hit = np.zeros(res * res, bool)
    hit[fr.texel] = True
    img = FillPlan(hit.reshape(res, res), radius=padding).apply(img.reshape(res, res, 3), np.array([0.0, 0.0, 1.0]))
    return img, p


def seam_excess(fr, face, world, truth, texel):
    """p99 of how much more the normals jump across the low's edges than the truth does (deg)."""
    from scipy.spatial import cKDTree

    side = face // 2
    out = []
    for f in range(6):
        mine, other = side == f, side != f
        d, j = cKDTree(fr.position[other]).query(fr.position[mine])
        near = d < 1.5 * texel
        jump = angle_deg(world[mine][near], world[other][j[near]])
        true_jump = angle_deg(truth[mine][near], truth[other][j[near]])
        out.append(jump - true_jump)
    return float(np.percentile(np.concatenate(out), 99))


def hard_edges(res, figures):
    from bakery.bake.maps import miss_colors
    from bakery.bake.verify import decode_map
    from bakery.config import BakeOptions, MapKind, RayNormals
    from bakery.pipeline import bake_meshes
    from bakery.preview.camera import look_from
    from bakery.preview.render import Maps, RenderOptions, compare_sheet
    from bakery.scenes import RoundedBox, hard_cube

    box = RoundedBox((1.0, 1.0, 1.0), 0.2)
    high, low = box.mesh(96, 32), hard_cube()
    print(f"## Hard edges: rounded box ({high.n_faces:,} triangles, radius 0.2) over a 12-triangle hard-edged cube, "
          f"{res}^2, --front 0.1 --rear 0.3\n")
    bakes, seconds = {}, {}
    for rn in (RayNormals.SMOOTH, RayNormals.LOW):
        best = None
        for _ in range(3):
            t0 = time.perf_counter()
            r = bake_meshes(high, low, BakeOptions(width=res, height=res, front=(0.1, False), rear=(0.3, False),
                                                   ray_normals=rn))
            dt = time.perf_counter() - t0
            best = dt if best is None else min(best, dt)
        bakes[rn.value], seconds[rn.value] = r, best
    ana, projection = analytic_map(box, low, res)
    fr, face, truth = projection.frames, projection.frames.face, projection.normal
    texel = 2.0 / (res / 3)
    print("| ray normals | bake s (in-process, best of 3) | misses | texel error vs analytic: mean (deg) | p99 | max "
          "| seam: jump across edges beyond the truth's, p99 (deg) |")
    print("|---|---|---|---|---|---|---|")
    for name, r in bakes.items():
        world = decode_map(fr, r.normal)
        e = angle_deg(world, truth)
        print(f"| {name} | {seconds[name]:.2f} | {r.report['counts']['miss_texels']} | {e.mean():.4f} | "
              f"{np.percentile(e, 99):.4f} | {e.max():.3f} | {seam_excess(fr, face, world, truth, texel):.2f} |")
    print()
    maps = {"analytic": ana, "smooth (default)": bakes["smooth"].normal, "low": bakes["low"].normal,
            "flat": np.broadcast_to(np.float32([0, 0, 1]), ana.shape).copy()}
    opts = RenderOptions(width=640, height=480)
    table = {}
    sheets = {}
    for set_name, dirs in view_directions().items():
        for name, m in maps.items():
            errs = []
            for i, d in enumerate(dirs):
                cam = look_from(low.vertices, d)
                sheet, st = compare_sheet(high, low, Maps(normal=m), cam, opts)
                errs.append(st["angle_deg"]["mean"])
                if set_name == "corner" and i == 7 and name in ("smooth (default)", "low"):
                    sheets[name] = sheet
            table[(set_name, name)] = float(np.mean(errs))
    if figures:
        from bakery.io.imageio import write_image

        os.makedirs(FIGURES, exist_ok=True)
        h, w = opts.height, opts.width
        # the high, the mapped low and its heat map: low rays above, smooth below
        rows = [np.concatenate([sheets[n][:h, :w], sheets[n][h:, :w], sheets[n][h:, w:]], axis=1)
                for n in ("low", "smooth (default)")]
        grid = np.concatenate(rows, axis=0)
        small = grid.reshape(grid.shape[0] // 2, 2, grid.shape[1] // 2, 2, 3).mean(axis=(1, 3))
        write_image(os.path.join(FIGURES, "hard_edges.png"), small, bits=8, linear=False)
        r = bake_meshes(high, low, BakeOptions(width=256, height=256, front=(0.1, False), rear=(0.3, False),
                                               ray_normals=RayNormals.LOW, maps=frozenset({MapKind.MISSES})))
        misses = miss_colors(r.images["misses"])
        write_image(os.path.join(FIGURES, "misses_low_rays.png"), misses[80:], bits=8, linear=False)  # the charts
        print(f"figures: {FIGURES}/hard_edges.png, misses_low_rays.png\n")
    print("Render error: mean angle between the high's and the mapped low's shading normals (deg), averaged over "
          "the views of each set (640 x 480, bakery's rasterizer):\n")
    names = list(maps)
    print("| views | " + " | ".join(names) + " | low / smooth | smooth - analytic |")
    print("|---|" + "---|" * (len(names) + 2))
    for set_name, dirs in list(view_directions().items()) + [("corner + edge", None)]:
        if dirs is None:  # the 20 views of edges and corners together
            vals = {n: (8 * table[("corner", n)] + 12 * table[("edge", n)]) / 20 for n in names}
            label = "edges and corners (20)"
        else:
            vals = {n: table[(set_name, n)] for n in names}
            label = f"{set_name} ({len(dirs)})"
        s, lo, a = vals["smooth (default)"], vals["low"], vals["analytic"]
        print(f"| {label} | " + " | ".join(f"{vals[n]:.3f}" for n in names) + f" | {lo / s:.2f}x | {s - a:+.4f} |")
    print()
    return high, low


def cage(high, low, res):
    from bakery.config import BakeOptions
    from bakery.pipeline import bake_meshes

    d = 0.1
    cage_mesh = dataclasses.replace(low, vertices=low.vertices + d * np.sign(low.vertices) / np.sqrt(3), uv=None,
                                    normals=None, name="cage")
    t0 = time.perf_counter()
    caged = bake_meshes(high, low, BakeOptions(width=res, height=res, rear=(0.3, False)), cage=cage_mesh)
    t_cage = time.perf_counter() - t0
    smooth = bake_meshes(high, low, BakeOptions(width=res, height=res, front=(d, False), rear=(0.3, False)))
    hit = smooth.hit
    e = angle_deg(caged.normal[hit], smooth.normal[hit])
    print(f"## Cage: the cube pushed out {d} along its smooth normals, against --ray-normals smooth --front {d}\n")
    print("| texels | mean diff (deg) | max diff (deg) | max height diff | cage bake s |")
    print("|---|---|---|---|---|")
    print(f"| {int(hit.sum())} | {e.mean():.2e} | {e.max():.2e} | {np.abs(caged.height - smooth.height)[hit].max():.1e} "
          f"| {t_cage:.2f} |\n")


def parts(res):
    from bakery.config import BakeOptions, Match
    from bakery.pipeline import bake_meshes
    from bakery.scenes import join_parts, two_parts

    highs, lows = two_parts()
    high, low = join_parts(highs), join_parts(lows)
    opts = dict(width=res, height=res, front=(0.3, False), rear=(0.3, False))
    matched = bake_meshes(high, low, BakeOptions(**opts))
    merged = bake_meshes(high, low, BakeOptions(**opts, match=Match.OFF))
    print(f"## Parts: B hovering 0.02 above A's top, A's high inset 0.15, --front 0.3 --rear 0.3, {res}^2; each part's "
          "texels against that part baked alone\n")
    print("| part | bake | texels | > 1 deg apart | p99 (deg) | max (deg) | max height diff |")
    print("|---|---|---|---|---|---|---|")
    for name in ("A", "B"):
        alone = bake_meshes(highs[name + "_high"], lows[name + "_low"], BakeOptions(**opts))
        hit = alone.hit
        for label, r in (("matched (default)", matched), ("--match off", merged)):
            e = angle_deg(r.normal[hit], alone.normal[hit])
            print(f"| {name} | {label} | {int(hit.sum())} | {int((e > 1).sum())} | {np.percentile(e, 99):.3f} | "
                  f"{e.max():.3g} | {np.abs(r.height[hit] - alone.height[hit]).max():.3g} |")
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--res", type=int, default=1024)
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args()
    high, low = hard_edges(args.res, not args.no_figures)
    cage(high, low, args.res)
    parts(args.res)


if __name__ == "__main__":
    main()
