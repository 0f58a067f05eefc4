"""The `bakery lightmap` job: a scene file in, lightmap.exr, scene.glb and report.json out, all
or nothing (staging.py).

scene.glb is the scene with its light map: the triangles in world coordinates (one node per node
of the input that holds triangles, its transform applied), NORMAL, TEXCOORD_0 (the materials'
UVs, when the scene has them; else the light-map UVs again: glTF numbers its sets without
gaps), TEXCOORD_1 (the light-map UVs), the materials (base colour,
metallic-roughness factors, emission with KHR_materials_emissive_strength, double-sidedness, the
base-colour and emissive textures, embedded) and the lights (KHR_lights_punctual). glTF has no
ratified light-map extension, so the map is named in every material's ``extras``::

    "extras": {"lightmap": {"uri": "lightmap.exr", "texCoord": 1, "quantity": "irradiance",
                            "shading": "diffuse radiance = baseColor * E / pi, plus emission"}}

and once in ``asset.extras.lightmap`` with the same keys: E is linear RGB irradiance (float EXR,
V up as in every bakery map; read with TEXCOORD_1 as glTF gives it), in the lights' units per
mesh unit squared.
"""

from __future__ import annotations

import os

import numpy as np

from bakery import __version__
from bakery.config import LightmapOptions
from bakery.stages import Progress, Timer, no_progress

NAMES = {"lightmap": "lightmap.exr", "scene": "scene.glb", "report": "report.json"}
CONVENTION = {"uri": "lightmap.exr", "texCoord": 1, "quantity": "irradiance",
              "shading": "diffuse radiance = baseColor * E / pi, plus emission"}


def lightmap_paths(outdir: str, overwrite: bool) -> dict[str, str]:
    """The outputs' paths; OutputError when one exists and overwrite is off, or the folder
    cannot be made."""
    from bakery.io.outputs import check_folder

    paths = {k: os.path.join(outdir, v) for k, v in NAMES.items()}
    check_folder(outdir, paths.values(), overwrite)
    return paths


def lightmap_files(scene_path: str, outdir: str, options: LightmapOptions, *, overwrite: bool = False,
                   progress: Progress = no_progress, command: list[str] | None = None) -> dict:
    """Load SCENE, bake its light map, write the outputs. Returns the report."""
    from bakery.io.outputs import write_json
    from bakery.io.staging import Staging, previous_outputs
    from bakery.lightmap.bake import bake_lightmap
    from bakery.lightmap.scene import load_scene

    paths = lightmap_paths(outdir, overwrite)  # before the slow part
    timer = Timer()
    progress("load", 0, 1)
    with timer.stage("load"):
        scene = load_scene(scene_path)
    progress("load", 1, 1)
    result = bake_lightmap(scene, options, progress=progress, timer=timer)
    report = result.report
    report["inputs"] = {"scene": os.path.abspath(scene_path)}
    report["bakery"] = {"version": __version__} | ({"command": list(command)} if command else {})
    report["convention"] = CONVENTION | {"units": report["irradiance"]["units"]}
    replace = previous_outputs(paths["report"])
    progress("write", 0, 1)
    from bakery.io.imageio import write_image

    with Staging(outdir) as stage:
        with timer.stage("write"):
            write_image(stage.path(paths["lightmap"]), result.E, bits="float", linear=True,
                        metadata={"bakery:quantity": "irradiance", "bakery:samples": options.samples,
                                  "bakery:bounces": options.bounces})
            save_scene_glb(stage.path(paths["scene"]), result.mesh, scene.lights)
        report["timings"] = dict(timer.t)
        report["outputs"] = {k: os.path.basename(v) for k, v in paths.items()}
        write_json(stage.path(paths["report"]), report)
        stage.commit(list(paths.values()), report=paths["report"], replace=replace)
    progress("write", 1, 1)
    return report


def _texture_bytes(tex) -> tuple[bytes, str] | None:
    """A material texture's encoded bytes and MIME type (PNG or JPEG), None for other formats."""
    if tex.blob is not None:
        data = tex.blob
    else:
        with open(tex.path, "rb") as fh:
            data = fh.read()
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return data, "image/png"
    if data[:3] == b"\xff\xd8\xff":
        return data, "image/jpeg"
    return None


def _quat_from_minus_z(d: np.ndarray) -> list[float]:
    """The rotation (x, y, z, w) taking -Z to the unit vector d."""
    a = np.array([0.0, 0.0, -1.0])
    c = float(np.dot(a, d))
    if c < -1 + 1e-12:
        return [1.0, 0.0, 0.0, 0.0]  # half a turn about X
    axis = np.cross(a, d)
    w = 1.0 + c
    q = np.array([axis[0], axis[1], axis[2], w])
    q /= np.linalg.norm(q)
    return [float(x) for x in q]


def save_scene_glb(path: str, mesh, lights: list) -> None:
    """Write the light-mapped scene (see the module's note): mesh in world coordinates with uv1,
    its parts as nodes, its materials, its lights. A mesh without uv1 is written as a plain
    scene (no TEXCOORD_1, no light map named): the closed-form rooms' files."""
    from bakery.io.export import GlbBuilder

    glb = GlbBuilder()
    view, add = glb.view, glb.accessor
    FLOAT, UINT, ARRAY, ELEMENT = glb.FLOAT, glb.UINT, glb.ARRAY, glb.ELEMENT
    mapped = mesh.uv1 is not None
    note = {"extras": {"lightmap": dict(CONVENTION)}} if mapped else {}
    doc: dict = {"asset": {"version": "2.0", "generator": f"bakery {__version__}", **note},
                 "scene": 0, "scenes": [{"nodes": []}], "nodes": [], "meshes": []}
    used: set[str] = set()
    # materials: the scene's, then a default for faces without one
    mats = list(mesh.materials)
    images: dict[int, int] = {}  # id(texture) -> texture index

    def texture(tex) -> int | None:
        if id(tex) in images:
            return images[id(tex)]
        got = _texture_bytes(tex)
        if got is None:
            return None
        data, mime = got
        doc.setdefault("images", []).append({"bufferView": view(data, None), "mimeType": mime})
        doc["samplers"] = [{"magFilter": 9729, "minFilter": 9987}]
        doc.setdefault("textures", []).append({"source": len(doc["images"]) - 1, "sampler": 0})
        images[id(tex)] = len(doc["textures"]) - 1
        return images[id(tex)]

    materials = []
    for m in mats:
        pbr = {"baseColorFactor": [float(x) for x in m.base_color], "metallicFactor": float(m.metallic),
               "roughnessFactor": float(m.roughness)}
        out = {"name": m.name or "material", "pbrMetallicRoughness": pbr, **note}
        if mesh.uv is not None and "base_color" in m.textures:
            t = texture(m.textures["base_color"])
            if t is not None:
                pbr["baseColorTexture"] = {"index": t}
        strength = max(m.emissive) if any(m.emissive) else 0.0
        if strength > 0:
            out["emissiveFactor"] = [float(x / max(strength, 1.0)) for x in m.emissive]
            if strength > 1.0:
                out["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": float(strength)}}
                used.add("KHR_materials_emissive_strength")
            if mesh.uv is not None and "emissive" in m.textures:
                t = texture(m.textures["emissive"])
                if t is not None:
                    out["emissiveTexture"] = {"index": t}
        if m.double_sided:
            out["doubleSided"] = True
        materials.append(out)
    F = mesh.n_faces
    if mesh.material is None or (mesh.material < 0).any():
        materials.append({"name": "default", **note})
    doc["materials"] = materials
    part = mesh.part if mesh.part is not None else np.zeros(F, np.int64)
    mat = mesh.material if mesh.material is not None else np.full(F, -1, np.int64)
    mat = np.where(mat < 0, len(materials) - 1, mat)
    names = list(mesh.part_names) or ["scene"]
    uv1 = None
    if mapped:
        uv1 = mesh.uv1.astype(np.float32).copy()
        uv1[:, 1] = 1.0 - uv1[:, 1]
    uv0 = None
    if mesh.uv is not None:
        uv0 = mesh.uv.astype(np.float32).copy()
        uv0[:, 1] = 1.0 - uv0[:, 1]
    for p in np.unique(part):
        faces_p = np.flatnonzero(part == p)
        verts, inverse = np.unique(mesh.faces[faces_p].reshape(-1), return_inverse=True)
        local = inverse.reshape(-1, 3).astype(np.uint32)
        attrs = {"POSITION": add(mesh.vertices[verts].astype(np.float32), FLOAT, "VEC3", ARRAY, minmax=True),
                 "NORMAL": add(mesh.normals[verts].astype(np.float32), FLOAT, "VEC3", ARRAY)}
        if uv1 is not None:
            attrs["TEXCOORD_1"] = add(uv1[verts], FLOAT, "VEC2", ARRAY)
        if uv0 is not None:
            attrs["TEXCOORD_0"] = add(uv0[verts], FLOAT, "VEC2", ARRAY)
        elif uv1 is not None:  # glTF numbers its sets without gaps: the light-map UVs stand in
            attrs["TEXCOORD_0"] = attrs["TEXCOORD_1"]
        prims = []
        for m in np.unique(mat[faces_p]):
            sel = mat[faces_p] == m
            prims.append({"attributes": attrs, "indices": add(local[sel].reshape(-1), UINT, "SCALAR", ELEMENT),
                          "material": int(m)})
        doc["meshes"].append({"name": names[p] if p < len(names) else f"part{p}", "primitives": prims})
        doc["nodes"].append({"name": doc["meshes"][-1]["name"], "mesh": len(doc["meshes"]) - 1})
        doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)
    if lights:
        defs = []
        for k, lt in enumerate(lights):
            d = {"type": lt.kind, "color": [float(c) for c in lt.color], "intensity": float(lt.intensity)}
            if lt.name:
                d["name"] = lt.name
            if lt.kind == "spot":
                d["spot"] = {"innerConeAngle": float(lt.inner), "outerConeAngle": float(lt.outer)}
            defs.append(d)
            node = {"name": lt.name or f"light{k}", "extensions": {"KHR_lights_punctual": {"light": k}}}
            if lt.kind != "directional":
                node["translation"] = [float(x) for x in lt.position]
            if lt.kind != "point":
                node["rotation"] = _quat_from_minus_z(np.asarray(lt.direction, np.float64))
            doc["nodes"].append(node)
            doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)
        doc["extensions"] = {"KHR_lights_punctual": {"lights": defs}}
        used.add("KHR_lights_punctual")
    if used:
        doc["extensionsUsed"] = sorted(used)
    glb.write(path, doc)
