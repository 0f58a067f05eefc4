#!/usr/bin/env python3
"""Writes this folder's Blender FBX files: bakery's own test scenes (generated for this project)
written as OBJ by bakery, imported into Blender and exported by Blender's FBX exporter (binary
FBX 7.4; Blender writes no ASCII FBX), and a hexagonal prism with n-gon caps instanced three
times, once mirrored. Needs `blender` on the PATH (Debian's package, 3.4, made these). The two
ASCII files (cubes_*.fbx) come from Assimp's test models instead (README.md).

Run by hand: python tests/data/fbx/make_fbx.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", ".."))

BPY = r'''
import bpy, sys, json
job = json.loads(sys.argv[sys.argv.index("--") + 1])
bpy.ops.wm.read_factory_settings(use_empty=True)
for path, name in job["objs"]:
    bpy.ops.wm.obj_import(filepath=path)
    obj = bpy.context.selected_objects[0]
    obj.name = obj.data.name = name
    if job.get("second_uv"):
        uv = obj.data.uv_layers.new(name="Lightmap")
        for loop in obj.data.loops:  # the second set: the first turned a quarter and halved
            u, v = obj.data.uv_layers[0].data[loop.index].uv
            uv.data[loop.index].uv = (0.25 + 0.5 * v, 0.25 + 0.5 * (1.0 - u))
    if job.get("texture"):
        mat = bpy.data.materials.new("Painted")
        mat.use_nodes = True
        tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
        img = bpy.data.images.new("bricks", 4, 4)
        img.filepath_raw = job["texture"]
        tex.image = img
        mat.node_tree.links.new(tex.outputs["Color"], mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"])
        obj.data.materials.append(mat)
if job.get("empty"):
    bpy.ops.object.camera_add()
if job.get("instances"):  # a hexagonal prism (n-gon caps), twice more as linked duplicates, one mirrored
    bpy.ops.mesh.primitive_cylinder_add(vertices=6, radius=0.5, depth=1.0, end_fill_type="NGON")
    prism = bpy.context.active_object
    prism.name = "prism"
    for name, x, sx in (("prism_copy", 1.5, 1.0), ("prism_mirrored", -1.5, -1.0)):
        dup = prism.copy()  # shares the mesh: an instance
        dup.name = name
        dup.location = (x, 0.0, 0.0)
        dup.scale = (sx, 1.0, 1.0)
        bpy.context.collection.objects.link(dup)
kw = dict(filepath=job["out"], use_selection=False, mesh_smooth_type=job.get("smooth", "OFF"), add_leaf_bones=False,
          bake_anim=False, path_mode="RELATIVE")
if job["axes"] == "yup_cm":  # Blender's default: Y up, the unit scale in the nodes (UnitScaleFactor 1: cm)
    kw.update(axis_up="Y", axis_forward="-Z", apply_scale_options="FBX_SCALE_NONE")
else:  # Z up in metres: UnitScaleFactor 100
    kw.update(axis_up="Z", axis_forward="Y", apply_scale_options="FBX_SCALE_ALL", global_scale=1.0)
bpy.ops.export_scene.fbx(**kw)
'''


def main() -> None:
    import json

    from bakery.mesh import save_obj
    from bakery.scenes import RoundedBox, hard_cube, two_parts

    with tempfile.TemporaryDirectory() as tmp:
        def obj(name, mesh):
            p = os.path.join(tmp, name + ".obj")
            save_obj(p, mesh)
            return p

        box_high, box_low = obj("box_high", RoundedBox().mesh(16, 6)), obj("box_low", hard_cube())
        highs, lows = two_parts()
        jobs = [
            {"objs": [[box_high, "box_high"]], "axes": "yup_cm", "out": "box_high_yup_cm.fbx"},
            {"objs": [[box_low, "box_low"]], "axes": "yup_cm", "out": "box_low_yup_cm.fbx"},
            {"objs": [[box_high, "box_high"]], "axes": "zup_m", "out": "box_high_zup_m.fbx"},
            {"objs": [[box_low, "box_low"]], "axes": "zup_m", "out": "box_low_zup_m.fbx"},
            {"objs": [[obj(n, m), n] for n, m in highs.items()], "axes": "yup_cm", "out": "two_parts_high.fbx"},
            {"objs": [[obj(n, m), n] for n, m in lows.items()], "axes": "yup_cm", "out": "two_parts_low.fbx"},
            {"objs": [[box_low, "box_low"]], "axes": "yup_cm", "out": "box_low_smoothing_groups.fbx",
             "smooth": "FACE"},
            {"objs": [[box_low, "box_low"]], "axes": "yup_cm", "out": "box_low_two_uv_sets.fbx", "second_uv": True},
            {"objs": [[box_low, "box_low"]], "axes": "yup_cm", "out": "missing_texture.fbx",
             "texture": "//bricks_not_here.png"},
            {"objs": [], "axes": "yup_cm", "out": "no_meshes.fbx", "empty": True},
            {"objs": [], "axes": "yup_cm", "out": "instances_ngons_mirrored.fbx", "instances": True},
        ]
        for job in jobs:
            job["out"] = os.path.join(HERE, job["out"])
            r = subprocess.run(["blender", "-b", "--factory-startup", "--python-expr", BPY, "--", json.dumps(job)],
                               capture_output=True, text=True)
            if r.returncode != 0 or not os.path.exists(job["out"]):
                sys.exit(f"blender failed on {job['out']}: {r.stdout[-2000:]}{r.stderr[-2000:]}")
            print("wrote", job["out"], os.path.getsize(job["out"]), "bytes")


if __name__ == "__main__":
    main()
