#!/usr/bin/env python3
"""FBX reading: bakery's FBX path (Assimp, assimp-py) against its OBJ reader on a 1M-triangle
high, and the two candidate loaders side by side (Assimp, and ufbx through pyufbx when it is
installed): time to read, and what each gives of what a bake needs.

The high (a cube sphere of 1,009,200 triangles with its radial normals) is written as OBJ by
bakery and turned into a binary FBX by Blender (`blender` on the PATH). Prints the manual's table (docs/).

Run by hand: python samples/bench_fbx.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

BPY = r'''
import bpy, sys
src, dst = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.obj_import(filepath=src)
bpy.ops.export_scene.fbx(filepath=dst, mesh_smooth_type="OFF", add_leaf_bones=False, bake_anim=False)
'''


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from bakery.mesh import load_mesh, save_obj
    from bakery.scenes import sphere

    if shutil.which("blender") is None:
        sys.exit("needs blender on the PATH to write the FBX")
    with tempfile.TemporaryDirectory() as tmp:
        high = sphere(1.0, 290)  # 1,009,200 triangles
        obj, fbx = os.path.join(tmp, "high.obj"), os.path.join(tmp, "high.fbx")
        save_obj(obj, high)
        subprocess.run(["blender", "-b", "--factory-startup", "--python-expr", BPY, "--", obj, fbx], check=True,
                       capture_output=True)
        t_obj, m_obj = best(lambda: load_mesh(obj, texture=False), args.repeat)
        t_fbx, m_fbx = best(lambda: load_mesh(fbx, texture=False), args.repeat)
        print(f"## Reading a {m_obj.n_faces:,}-triangle high (best of {args.repeat})\n")
        print("| reader | s | x OBJ | triangles | normals per corner | UV sets | unit, axes |")
        print("|---|---|---|---|---|---|---|")
        print(f"| bakery OBJ (numpy) | {t_obj:.2f} | 1.00 | {m_obj.n_faces:,} | yes | 1 | - |")
        print(f"| bakery FBX (Assimp, assimp-py) | {t_fbx:.2f} | {t_fbx / t_obj:.2f} | {m_fbx.n_faces:,} | yes | all | "
              f"unit from the file, axes by Assimp |")
        try:
            import ufbx
        except ImportError:
            print("| ufbx (pyufbx) | not installed | | | | | |")
        else:
            def ufbx_read():
                s = ufbx.load_file(fbx)
                m = s.meshes[0]
                return s, m, np.array(m.vertex_positions), np.array(m.indices)
            t_u, (s, m, pos, idx) = best(ufbx_read, args.repeat)
            nrm = m.vertex_normals
            print(f"| ufbx (pyufbx 0.0.7) | {t_u:.2f} | {t_u / t_obj:.2f} | {m.num_triangles:,} | values only "
                  f"({0 if nrm is None else len(nrm):,}; no index arrays) | first only, no indices | "
                  f"unit {s.settings.unit_meters} m, axes read |")
        print()


if __name__ == "__main__":
    main()
