#!/usr/bin/env python3
"""The manual's picture of the texturing map set on a real asset: Keenan Crane's spot (its own
5,856-triangle mesh and UVs as the low; the mesh welded and Loop-subdivided twice as the high,
with spot's texture and two materials, a rough body and a metal, glowing head), every map of one
bake in a labelled sheet.

Run by hand: python samples/figure_mapset.py [OUT.png]   (default docs/figures/mapset_spot.png)
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))

MAPS = ["normal", "object_normal", "ao", "bent_normal", "curvature", "thickness", "position", "id", "color",
        "opacity", "roughness", "metallic", "emissive"]


def main() -> None:
    import trimesh

    from bakery.io.imageio import read_image, write_image
    from bakery.mesh import load_mesh, save_obj
    from bakery.preview.render import _text

    out_png = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "..", "docs", "figures", "mapset_spot.png")
    data = os.path.join(HERE, "..", "tests", "data")
    tmp = tempfile.mkdtemp(prefix="bakery-figure-")
    try:
        spot = load_mesh(os.path.join(data, "spot_triangulated.obj"))
        welded = trimesh.Trimesh(spot.vertices, spot.faces)  # the UV seams joined
        v, f = trimesh.remesh.subdivide_loop(welded.vertices, welded.faces, iterations=2)
        # the high keeps spot's texture: each triangle takes the UV map of the spot triangle its
        # centre's normal line meets (continued past that triangle's edges), so no triangle of
        # the high spans a seam of the texture
        from bakery.bake.rays import RayCaster
        from bakery.mesh import face_normals

        centre = v[f].mean(axis=1)
        fn, _ = face_normals(v, f)
        caster = RayCaster(spot.vertices, spot.faces)
        hits = caster.closest_hits(centre, fn, 0.1, 0.1)
        caster.close()
        T = spot.vertices[spot.faces[np.maximum(hits.face, 0)]]  # (F, 3, 3)
        e1, e2 = T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]
        d = v[f] - T[:, None, 0]  # each corner from the spot triangle's first corner
        g = np.stack([[np.einsum("ij,ij->i", a, b) for b in (e1, e2)] for a in (e1, e2)])  # (2, 2, F)
        rhs = np.stack([np.einsum("fkj,fj->fk", d, e) for e in (e1, e2)], axis=-1)  # (F, 3, 2)
        st = np.linalg.solve(np.moveaxis(g, -1, 0)[:, None], rhs[..., None])[..., 0]  # (F, 3, 2)
        TU = spot.uv[spot.faces[np.maximum(hits.face, 0)]]
        uv = (TU[:, None, 0] + st[..., :1] * (TU[:, None, 1] - TU[:, None, 0])
              + st[..., 1:] * (TU[:, None, 2] - TU[:, None, 0])).reshape(-1, 2)
        head = v[f].mean(axis=1)[:, 2] > 0.35  # the front of the cow: another material
        lines = ["mtllib high.mtl"] + [f"v {a:.7f} {b:.7f} {c:.7f}" for a, b, c in v]
        lines += [f"vt {a:.7f} {b:.7f}" for a, b in uv]  # three per triangle, in triangle order
        for name, sel in (("body", ~head), ("head", head)):
            lines.append(f"usemtl {name}")
            lines += [f"f {a + 1}/{3 * k + 1} {b + 1}/{3 * k + 2} {c + 1}/{3 * k + 3}"
                      for k, (a, b, c) in zip(np.flatnonzero(sel), f[sel])]
        with open(os.path.join(tmp, "high.obj"), "w") as fh:
            fh.write("\n".join(lines) + "\n")
        shutil.copy(os.path.join(data, "spot_texture.png"), os.path.join(tmp, "spot_texture.png"))
        with open(os.path.join(tmp, "high.mtl"), "w") as fh:
            fh.write("newmtl body\nmap_Kd spot_texture.png\nPr 0.8\nPm 0\n"
                     "newmtl head\nmap_Kd spot_texture.png\nPr 0.25\nPm 1\nKe 0.9 0.5 0.1\n")
        save_obj(os.path.join(tmp, "low.obj"), spot)
        exe = shutil.which("bakery")
        cmd = ([exe] if exe else [sys.executable, "-m", "cli"]) + [
            "bake", os.path.join(tmp, "high.obj"), "--low", os.path.join(tmp, "low.obj"), "-o",
            os.path.join(tmp, "out"), "--res", "512", "--maps", ",".join(MAPS), "--ao-rays", "256",
            "--supersample", "2", "--quiet"]
        subprocess.run(cmd, check=True)
        cell = 256
        panels = []
        for name in MAPS:
            stem = {"curvature": "curvature.png", "position": "position.png"}.get(name, f"{name}.png")
            img, _ = read_image(os.path.join(tmp, "out", stem))
            img = img[:, :, :3] if img.shape[2] >= 3 else np.repeat(img[:, :, :1], 3, axis=2)
            img = img[::2, ::2]
            panel = np.full((cell + 24, cell, 3), 0.08, np.float32)
            panel[24:] = img
            panels.append(panel)
        while len(panels) % 5:  # a full last row
            panels.append(np.full_like(panels[0], 0.08))
        rows = [np.concatenate(panels[i:i + 5], axis=1) for i in range(0, len(panels), 5)]
        import OpenImageIO as oiio

        buf = oiio.ImageBuf(np.ascontiguousarray(np.concatenate(rows, axis=0)))
        for k, name in enumerate(MAPS):
            _text(buf, (k % 5) * cell + 6, (k // 5) * (cell + 24) + 18, name, 16)
        write_image(out_png, buf.get_pixels(oiio.FLOAT), bits=8, linear=False)
        print(f"wrote {out_png}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
