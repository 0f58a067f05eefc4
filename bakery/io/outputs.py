"""Writing a bake's outputs: the file names a bake writes, the overwrite check, the maps and
their mip chains (encoded in parallel, each file atomically), the low it was baked onto
(low.glb, low.obj), the compare sheet, and report.json.
"""

from __future__ import annotations

import functools
import json
import os
from typing import TYPE_CHECKING

import numpy as np

from bakery.bake.maps import requested
from bakery.config import BakeOptions
from bakery.conventions import Convention, encode_normal
from bakery.errors import OutputError
from bakery.io.imageio import Format, write_image
from bakery.mesh import Mesh
from bakery.stages import Timer

if TYPE_CHECKING:
    from bakery.bake.result import BakeResult


def output_paths(outdir: str, options: BakeOptions, *, with_low: bool = False, tiles=(None,)) -> dict[str, str]:
    """Files a bake writes in outdir, by name; with_low adds the low mesh files. With
    options.name, every file name starts with NAME_ (crate_normal.png, crate_low.glb; with
    --names painter the maps' names start with it already). tiles : the UDIM tile numbers (None:
    no tiles), each map's files once per tile (normal.1001.png, key "normal.1001")."""
    out = {}
    painter = options.names == "painter"
    for key, path in _output_paths(outdir, options, with_low, tuple(tiles)).items():
        is_map = key.split(".")[0].split("_mip")[0] in {s.stem for s in requested(options)}
        out[key] = path if painter and is_map else _prefixed(path, options.name)
    return out


def tile_key(key: str, number: int | None) -> str:
    """The paths' key of a map's file in a UDIM tile (the key itself without tiles)."""
    return key if number is None else f"{key}.{number}"


def _prefixed(path: str, name: str) -> str:
    if not name:
        return path
    folder, base = os.path.split(path)
    return os.path.join(folder, f"{name}_{base}")


def _output_paths(outdir: str, options: BakeOptions, with_low: bool, tiles: tuple) -> dict[str, str]:
    from bakery.bake.udim import tiled_path

    out = {}
    specs = requested(options)
    n = 0
    if options.mips:
        from bakery.bake.mips import level_sizes

        n = len(level_sizes(options.height, options.width))
    for number in tiles:
        for spec in specs:
            path = os.path.join(outdir, spec.file_name(options))
            out[tile_key(spec.stem, number)] = tiled_path(path, number)
            if not options.mips or spec.mip is None:
                continue
            base, ext = os.path.splitext(path)
            if options.mip_container == "exr":
                out[tile_key(f"{spec.stem}_mips", number)] = tiled_path(base + "_mips.exr", number)
            else:
                for lvl in range(1, n):
                    out[tile_key(f"{spec.stem}_mip{lvl}", number)] = tiled_path(f"{base}_mip{lvl}{ext}", number)
    if options.preview:
        out["preview"] = os.path.join(outdir, "preview.png")
        out["preview_json"] = os.path.join(outdir, "preview.json")
        # the review page (bakery/review.py) and its folder of thumbnails
        out["review"] = os.path.join(outdir, "review.html")
        out["review_files"] = os.path.join(outdir, "review_files")
    if options.write_cage:
        out["cage"] = os.path.join(outdir, "cage.obj")
    if with_low:
        out["low_glb"] = os.path.join(outdir, "low.glb")
        out["low_obj"] = os.path.join(outdir, "low.obj")
        out["low_mtl"] = os.path.join(outdir, "low.mtl")
    out["report"] = os.path.join(outdir, "report.json")
    return out


def check_outputs(outdir: str, options: BakeOptions, overwrite: bool, *, with_low: bool = False,
                  tiles=(None,)) -> dict[str, str]:
    """Paths to write; raises OutputError if any exists and overwrite is off."""
    paths = output_paths(outdir, options, with_low=with_low, tiles=tiles)
    check_folder(outdir, paths.values(), overwrite)
    return paths


def check_folder(outdir: str, paths, overwrite: bool) -> None:
    """Before the slow part: the output folder can be made and written in, and none of the paths
    exists unless overwrite is on (OutputError)."""
    if os.path.exists(outdir) and not os.path.isdir(outdir):
        raise OutputError(f"output {outdir} exists and is not a directory")
    # the nearest existing folder on the way must be one we can write in
    ancestor = os.path.abspath(outdir)
    while not os.path.exists(ancestor):
        ancestor = os.path.dirname(ancestor)
    if not os.path.isdir(ancestor):
        raise OutputError(f"cannot create output folder {outdir}: {ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write output folder {outdir}: no write permission in {ancestor}")
    existing = [p for p in paths if os.path.exists(p)]
    if existing and not overwrite:
        raise OutputError(f"{existing[0]} exists (use --overwrite to replace it)")


def write_result(result: BakeResult, paths: dict[str, str], options: BakeOptions, timer: Timer,
                 high: Mesh | None = None) -> None:
    """Write maps and the report: all of them staged, then moved into place together, replacing
    the earlier bake in the folder (the files its report lists); nothing when this fails or is
    interrupted (staging.py)."""
    from bakery.io.staging import Staging, previous_outputs

    finals = paths
    replace = previous_outputs(finals["report"])
    with Staging(os.path.dirname(finals["report"]) or ".") as stage:
        paths = {k: stage.path(v) for k, v in finals.items()}
        _write_staged(result, paths, options, timer, high)
        with timer.stage("write"):
            stage.commit(list(finals.values()), report=finals["report"], replace=replace)


def _write_staged(result: BakeResult, paths: dict[str, str], options: BakeOptions, timer: Timer,
                  high: Mesh | None) -> None:
    jobs = []
    for number, images, coverage, _, rebaked in result.tiles:
        for spec in requested(options):
            # the pixels are encoded in the job itself: encoding and writing of all the files
            # run in parallel (numpy and OpenImageIO release the GIL)
            jobs.append(dict(path=paths[tile_key(spec.stem, number)],
                             image=functools.partial(spec.encode, images[spec.channel], result.report, options),
                             bits=spec.bits(options), linear=spec.linear, dither=spec.dither(options),
                             metadata=spec.metadata(result.report, options)))
        if options.mips:
            with timer.stage("mips"):
                jobs += _mip_jobs(result, images, coverage, rebaked, number, paths, options)
    with timer.stage("write"):
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max(1, min(len(jobs), 2 * (os.cpu_count() or 1)))) as pool:
            for f in [pool.submit(_write_job, dict(j)) for j in jobs]:
                f.result()
    if "low_glb" in paths:
        with timer.stage("write"):
            _write_low(result, paths, options)
    if "cage" in paths:
        from bakery.io.export import save_cage

        with timer.stage("write"):
            save_cage(paths["cage"], result.low, result.cage)
    if "preview" in paths:
        with timer.stage("preview"):
            _write_preview(result, paths, high)
    result.report["timings"] = dict(timer.t)
    result.report["outputs"] = {k: os.path.basename(v) for k, v in paths.items()}
    write_json(paths["report"], result.report)
    if "review" in paths:
        from bakery.review import write_review

        with timer.stage("preview"):
            write_review([os.path.dirname(paths["report"])], paths["review"],
                         title=f"bakery bake: {os.path.basename(result.report.get('inputs', {}).get('high', 'bake'))}")


def _write_job(job: dict) -> None:
    from bakery.io.imageio import write_mipmapped_exr

    if callable(job.get("image")):
        job["image"] = np.asarray(job["image"](), np.float32)
    levels = job.pop("levels", None)
    if levels is not None:
        job.pop("image")
        job.pop("dither", None)
        write_mipmapped_exr(job.pop("path"), levels, **job)
    else:
        write_image(job.pop("path"), job.pop("image"), **job)


def _mip_jobs(result: BakeResult, images: dict, coverage: np.ndarray, rebaked, number, paths: dict[str, str],
              options: BakeOptions) -> list[dict]:
    """Build every map's chain of one tile (or take the rebaked levels) and describe the files
    to write."""
    from bakery.bake.mips import MipLevel, build_chain, padding_levels

    jobs = []
    levels_report = {}
    for spec in requested(options):
        if spec.mip is None:
            continue
        name = spec.stem
        if options.mip_mode == "rebake":
            # level 0 and the rebaked levels, each prepared as the chain would hold it
            chain = []
            for level_images, cov in [(images, coverage)] + (rebaked or []):
                data = np.asarray(spec.prepare(level_images[spec.channel], result.report, options), dtype=np.float32)
                chain.append(MipLevel(data=data if data.ndim == 3 else data[:, :, None], coverage=cov.astype(np.float32)))
        else:
            chain = build_chain(spec.prepare(images[spec.channel], result.report, options), coverage,
                                spec.mip, padding=options.padding, normal_variance=options.normal_variance)
        levels_report[name] = len(chain)
        encoded = [spec.finish(lvl.data, lvl.length, options) for lvl in chain]
        if options.mip_container == "exr":
            path = paths[tile_key(f"{name}_mips", number)]
            jobs.append(dict(path=path, image=None, levels=encoded, bits="float" if spec.bits(options) == "float" else "half",
                             linear=spec.linear, metadata={"bakery:kind": name}))
        else:
            for i, data in enumerate(encoded[1:], start=1):
                jobs.append(dict(path=paths[tile_key(f"{name}_mip{i}", number)], image=data, bits=spec.bits(options),
                                 linear=spec.linear, dither=spec.dither(options),
                                 metadata={"bakery:kind": name, "bakery:mip_level": i}))
    if "mips" in result.report:  # (the tiles after the first)
        return jobs
    result.report["mips"] = {"mode": options.mip_mode, "container": options.mip_container, "levels": levels_report,
                             "padding_survives_levels": padding_levels(options.padding)}
    n = max(levels_report.values()) if levels_report else 0
    if n > padding_levels(options.padding):
        result.report["warnings"].append(
            f"padding of {options.padding} texels keeps charts clear for {padding_levels(options.padding)} of {n} mip "
            "levels when an engine builds mips itself; bakery's own chain pads every level")
    return jobs


def _write_preview(result: BakeResult, paths: dict[str, str], high: Mesh) -> None:
    """The compare sheet of the bake: high, low, low with its maps, heat map; and its statistics."""
    from bakery.bake.mips import linear_to_srgb
    from bakery.preview.camera import orbit
    from bakery.preview.render import Maps, RenderOptions, compare_sheet

    low = result.low
    cam = orbit(low.vertices[np.unique(low.faces)], 30.0, 20.0)
    maps = Maps(normal=result.normal, color=None if result.color is None else linear_to_srgb(result.color))
    mapped = None
    if result.report["rays"]["source"] == "smooth normals":
        # the mapped low displaced by its own height map, along the rays that measured it: the
        # silhouettes agree, and the heat map shows the map's error, not parallax
        from bakery.preview.displace import auto_segments, displace

        n = auto_segments(low, result.height.shape, max_triangles=300_000)  # enough for a 640x480 sheet
        mapped, _ = displace(low, result.height, segments=n)
    sheet, stats = compare_sheet(high, low, maps, cam, RenderOptions(width=640, height=480, supersample=2),
                                 misses=result.coverage & ~result.hit, mapped=mapped)
    write_image(paths["preview"], sheet, bits=8, linear=False, dither=True)
    write_json(paths["preview_json"], stats)
    result.report["preview"] = stats


def _png_bytes(image: np.ndarray, *, bits: int = 16, linear: bool = True) -> bytes:
    """An image encoded as PNG bytes (for a map a GLB embeds in another encoding than its file)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="bakery-glb-") as tmp:
        p = os.path.join(tmp, "map.png")
        write_image(p, image, bits=bits, linear=linear)
        with open(p, "rb") as fh:
            return fh.read()


def _write_low(result: BakeResult, paths: dict[str, str], options: BakeOptions) -> None:
    """low.glb (TANGENT and the maps glTF has a slot for embedded: normal, base colour,
    occlusion, emissive, metallic-roughness) and low.obj + low.mtl naming the map files. A UDIM
    bake's low references no maps (glTF has no tiles)."""
    from bakery.io.export import save_glb, save_obj_with_material, split_for_tangents

    low = result.low
    tangents = None
    mesh = low
    if result.normal is not None:
        mesh, tangents = split_for_tangents(low, result.tangent, result.sign)
    read = lambda key: open(paths[key], "rb").read()  # noqa: E731
    png = textures = color_png = None
    if result.tiles[0][0] is None:
        textures = {}
        if result.normal is not None:
            # glTF wants an OpenGL-convention PNG: the file itself, or one encoded for the GLB
            png = (read("normal") if options.format is not Format.EXR and options.convention is Convention.GL
                   else _png_bytes(encode_normal(result.normal, Convention.GL)))
        color_png = read("color") if "color" in paths else None
        if "ao" in paths:
            textures["occlusion"] = read("ao") if paths["ao"].endswith(".png") else _png_bytes(result.images["ao"])
        if "emissive" in paths:
            textures["emissive"] = read("emissive")
        if "roughness" in paths or "metallic" in paths:
            shape = result.coverage.shape
            rough = result.images.get("roughness", np.full(shape, 0.5, np.float32))
            metal = result.images.get("metallic", np.zeros(shape, np.float32))
            textures["metallic_roughness"] = _png_bytes(np.stack([np.zeros(shape, np.float32), rough, metal], axis=2),
                                                        bits=8)
    save_glb(paths["low_glb"], mesh, tangents, png, color_png,
             extras={"bakery": {"conventions": result.report["conventions"]}}, textures=textures)
    name = lambda key: os.path.basename(paths[key]) if key in paths else None  # noqa: E731
    save_obj_with_material(paths["low_obj"], mesh, name("normal"), name("color"),
                           extra={"map_Ke": name("emissive"), "map_Pr": name("roughness"), "map_Pm": name("metallic")})


def write_json(path: str, data: dict) -> None:
    """Write JSON atomically (NaN and Inf refused)."""
    from bakery.mesh import _atomic_write

    _atomic_write(path, [(json.dumps(data, indent=2, allow_nan=False) + "\n").encode()])

