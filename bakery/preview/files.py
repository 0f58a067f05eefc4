"""`bakery preview` on files: load the mesh and maps, render, write the image, AOV or sheet."""

from __future__ import annotations

import os

import numpy as np

from bakery.conventions import Convention, decode_normal
from bakery.errors import InputError, OptionError, OutputError
from bakery.io.imageio import read_image, write_image
from bakery.io.outputs import write_json
from bakery.mesh import Mesh, load_mesh
from bakery.preview.camera import Camera, orbit
from bakery.preview.render import Maps, RenderOptions, compare_sheet, prepare, render

AOVS = ("normal", "depth", "uv", "mip-level")


def load_maps(normal: str | None, bump: str | None, color: str | None, *, convention: Convention = Convention.GL,
              bump_scale: float = 1.0, ao: str | None = None, light: str | None = None) -> Maps:
    """Maps from files: a normal map decoded to unit vectors; a bump map to heights in mesh units
    (using bakery's scale/offset metadata when present, times bump_scale); a colour map as sRGB;
    an ambient-occlusion map and a light map (first channel) as they are."""
    n = b = c = None
    if normal:
        img, _ = _read(normal, "normal map", "--normal")
        v = decode_normal(img[:, :, :3], convention)
        n = v / np.maximum(np.linalg.norm(v, axis=2, keepdims=True), 1e-12)
    if bump:
        img, attrs = _read(bump, "bump map", "--bump")
        scale = float(attrs.get("bakery:height_scale", 1.0))
        offset = float(attrs.get("bakery:height_offset", 0.0))
        b = (offset + scale * img[:, :, 0].astype(np.float64)) * bump_scale
    if color:
        img, _ = _read(color, "colour map", "--color")
        c = img[:, :, :3] if img.shape[2] >= 3 else np.repeat(img[:, :, :1], 3, axis=2)
    scalars = {name: _read(path, what, flag)[0][:, :, 0].astype(np.float64) if path else None
               for name, path, what, flag in (("ao", ao, "ambient-occlusion map", "--ao"),
                                              ("light", light, "light map", "--light-map"))}
    return Maps(normal=n, bump=b, color=c, **scalars)


# what each map option takes, by the bakery:kind its files carry (files of other tools carry
# none, and are taken as they are)
KINDS = {"--normal": ("tangent-space normal",), "--bump": ("bump", "height"), "--color": ("color",),
         "--ao": ("ambient occlusion",), "--light-map": ("light map",), "--displace": ("height", "bump")}
# the option that takes a kind
OPTION_OF = {"tangent-space normal": "--normal", "bump": "--bump or --displace", "height": "--displace or --bump",
             "color": "--color", "ambient occlusion": "--ao", "light map": "--light-map"}


def _read(path: str, what: str, option: str | None = None):
    if not os.path.isfile(path):
        raise InputError(f"{what} not found: {path}")
    img, attrs = read_image(path)
    kind = attrs.get("bakery:kind")
    if option is not None and kind is not None and kind not in KINDS[option]:
        where = OPTION_OF.get(kind)
        raise OptionError(f"{option} {path}: the file is bakery's {kind} map, not a {what}"
                          + (f" (give it as {where})" if where else ""))
    return img, attrs


def make_camera(mesh: Mesh, *, eye=None, target=None, up=None, fov=35.0, view=None) -> Camera:
    """--eye/--target/--up/--fov, or --view AZ,EL around the mesh (default 30, 20)."""
    if eye is not None:
        if target is None:
            lo, hi = mesh.bounds()
            target = tuple((lo + hi) / 2)
        return Camera(eye=tuple(eye), target=tuple(target), up=tuple(up or (0.0, 1.0, 0.0)), fov=fov)
    az, el = view if view is not None else (30.0, 20.0)
    return orbit(mesh.vertices[np.unique(mesh.faces)], az, el, fov=fov)


def load_height(path: str) -> np.ndarray:
    """A height map in mesh units: height.exr as the bake writes it, or a bump PNG decoded with
    the offset and scale in its metadata."""
    img, attrs = _read(path, "height map", "--displace")
    h = img[:, :, 0].astype(np.float64)
    if "bakery:height_scale" in attrs:
        h = float(attrs.get("bakery:height_offset", 0.0)) + float(attrs["bakery:height_scale"]) * h
    return h


def preview_files(mesh_path: str, out: str, *, maps: Maps, high_path: str | None = None, options: RenderOptions,
                  camera_args: dict, aov: str | None = None, compare: bool = False, turntable: int = 0,
                  overwrite: bool = False, displace: str | None = None, tessellate: int | str = "auto",
                  displace_scale: float = 1.0) -> dict:
    """Render and write. Returns a summary (outputs, the compare statistics, the displacement).

    displace : a height map (mesh units): the mesh is tessellated (`tessellate` segments per
    edge, or "auto": about a texel of the height map) and moved by it (preview/displace.py), and
    the compare sheet's mapped low is the displaced one."""
    if aov is not None and aov not in AOVS:
        raise OptionError(f"--aov is one of {', '.join(AOVS)}")
    if aov is not None and not out.lower().endswith(".exr"):
        raise OptionError("--aov writes float data: give an .exr output")
    if compare and not high_path:
        raise OptionError("--compare needs --high")
    mesh = load_mesh(mesh_path, what="mesh", texture=False)
    if (maps.normal is not None or maps.bump is not None or maps.color is not None) and mesh.uv is None:
        raise InputError(f"{mesh_path}: has no UVs to apply the maps with")
    camera = make_camera(mesh, **camera_args)
    outputs = []
    summary: dict = {"outputs": outputs}
    shown = mesh
    if displace is not None:
        from bakery.preview.displace import auto_segments
        from bakery.preview.displace import displace as displaced

        if mesh.uv is None:
            raise InputError(f"{mesh_path}: has no UVs to displace it with")
        height = load_height(displace)
        n = auto_segments(mesh, height.shape) if tessellate == "auto" else int(tessellate)
        shown, summary["displacement"] = displaced(mesh, height, segments=n, scale=displace_scale)
    cams = [camera]
    paths = [out]
    if turntable and turntable > 1:
        view = camera_args.get("view") or (30.0, 20.0)
        stem, ext = os.path.splitext(out)
        cams = [orbit(mesh.vertices[np.unique(mesh.faces)], view[0] + 360.0 * i / turntable, view[1],
                      fov=camera_args.get("fov", 35.0)) for i in range(turntable)]
        paths = [f"{stem}_{i:03d}{ext}" for i in range(turntable)]
    stats_paths = [os.path.splitext(p)[0] + ".json" for p in paths] if compare else []
    _refuse(paths + stats_paths, overwrite)
    from bakery.io.staging import Staging

    # every frame (and sheet) staged, all of them moved into place at the end, or none
    with Staging(os.path.dirname(os.path.abspath(out))) as stage:
        if compare:
            high = load_mesh(high_path, what="high mesh", texture=False)
            for cam, path, stats_path in zip(cams, paths, stats_paths):
                sheet, stats = compare_sheet(high, mesh, maps, cam, options, mapped=shown if displace else None)
                if displace is not None:
                    stats["displacement"] = summary["displacement"]
                write_image(stage.path(path), sheet, bits=8, linear=False, dither=True)
                write_json(stage.path(stats_path), stats)
                summary.setdefault("stats", stats)  # the first view's, for the summary line
                summary.setdefault("sheets", []).append(stats)
        else:
            prep = prepare(shown, maps, options.filter)  # once for every frame
            for cam, path in zip(cams, paths):
                frame = render(prep, cam, options=options)
                if aov is None:
                    write_image(stage.path(path), frame.image, bits=8, linear=False, dither=True)
                else:
                    data = {"normal": frame.normal, "depth": frame.depth[..., None], "uv": frame.uv,
                            "mip-level": frame.mip_level[..., None]}[aov]
                    write_image(stage.path(path), np.concatenate([data, frame.mask[..., None].astype(np.float32)],
                                                                 axis=2),
                                bits="float", linear=True, metadata={"bakery:aov": aov, "bakery:alpha": "coverage"})
        finals = [p for pair in zip(paths, stats_paths) for p in pair] if compare else paths
        stage.commit(finals)
    outputs += finals
    return summary


def lightmap_preview_files(mesh_path: str, lightmap_path: str, out: str, *, width: int, height: int,
                           supersample: int = 1, exposure: float | None = None, camera_args: dict,
                           overwrite: bool = False, filter: str = "trilinear") -> dict:
    """A light-mapped scene (bakery lightmap's scene.glb and lightmap.exr) rendered to `out`."""
    from bakery.io.imageio import read_image
    from bakery.io.staging import Staging
    from bakery.preview.lightmapped import render_lightmapped

    _refuse([out], overwrite)
    mesh = load_mesh(mesh_path, what="scene", texture=False)
    if mesh.uv1 is None:
        raise InputError(f"{mesh_path}: has no light-map UVs (TEXCOORD_1): give the scene.glb bakery lightmap wrote")
    if not os.path.isfile(lightmap_path):
        raise InputError(f"--lightmap {lightmap_path}: no such file")
    E, attrs = read_image(lightmap_path)
    if E.ndim != 3 or E.shape[2] < 3:
        raise InputError(f"--lightmap {lightmap_path}: not an RGB light map")
    camera = make_camera(mesh, **camera_args)
    img, info = render_lightmapped(mesh, E, camera, width=width, height=height, supersample=supersample,
                                   exposure=exposure, filter=filter)
    with Staging(os.path.dirname(os.path.abspath(out))) as stage:
        write_image(stage.path(out), img, bits=8, linear=False, dither=True,
                    metadata={"bakery:exposure_stops": info["exposure_stops"]})
        stage.commit([out])
    return {"outputs": [out], **info}


def _refuse(paths, overwrite):
    for p in paths:
        if os.path.exists(p) and not overwrite:
            raise OutputError(f"{p} exists (use --overwrite to replace it)")
