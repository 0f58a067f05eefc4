"""Writing a bake's outputs: the file names a bake writes, the overwrite check, the maps and
their mip chains (encoded in parallel, each file atomically), the low it was baked onto
(low.glb, low.obj), the compare sheet, and report.json.
"""

from __future__ import annotations

import json
import os
from typing import TYPE_CHECKING

import numpy as np

from .config import BakeOptions
from .conventions import Convention, encode_normal
from .errors import OutputError
from .imageio import Format, write_image
from .maps import requested
from .mesh import Mesh
from .stages import Timer

if TYPE_CHECKING:
    from .pipeline import BakeResult


def output_paths(outdir: str, options: BakeOptions, *, with_low: bool = False) -> dict[str, str]:
    """Files a bake writes in outdir, by name; with_low adds the low mesh files. With
    options.name, every file name starts with NAME_ (crate_normal.png, crate_low.glb)."""
    return {key: _prefixed(path, options.name) for key, path in _output_paths(outdir, options, with_low).items()}


def _prefixed(path: str, name: str) -> str:
    if not name:
        return path
    folder, base = os.path.split(path)
    return os.path.join(folder, f"{name}_{base}")


def _output_paths(outdir: str, options: BakeOptions, with_low: bool) -> dict[str, str]:
    out = {}
    specs = requested(options)
    for spec in specs:
        out[spec.stem] = os.path.join(outdir, spec.file_name(options))
    if options.mips:
        from .mips import level_sizes

        n = len(level_sizes(options.height, options.width))
        for spec in specs:
            if spec.mip is None:
                continue
            base, ext = os.path.splitext(out[spec.stem])
            if options.mip_container == "exr":
                out[f"{spec.stem}_mips"] = base + "_mips.exr"
            else:
                for lvl in range(1, n):
                    out[f"{spec.stem}_mip{lvl}"] = f"{base}_mip{lvl}{ext}"
    if options.preview:
        out["preview"] = os.path.join(outdir, "preview.png")
        out["preview_json"] = os.path.join(outdir, "preview.json")
    if options.write_cage:
        out["cage"] = os.path.join(outdir, "cage.obj")
    if with_low:
        out["low_glb"] = os.path.join(outdir, "low.glb")
        out["low_obj"] = os.path.join(outdir, "low.obj")
        out["low_mtl"] = os.path.join(outdir, "low.mtl")
    out["report"] = os.path.join(outdir, "report.json")
    return out


def check_outputs(outdir: str, options: BakeOptions, overwrite: bool, *, with_low: bool = False) -> dict[str, str]:
    """Paths to write; raises OutputError if any exists and overwrite is off."""
    paths = output_paths(outdir, options, with_low=with_low)
    if os.path.exists(outdir) and not os.path.isdir(outdir):
        raise OutputError(f"output {outdir} exists and is not a directory")
    # checked before the bake: the nearest existing folder on the way must be one we can write in
    ancestor = os.path.abspath(outdir)
    while not os.path.exists(ancestor):
        ancestor = os.path.dirname(ancestor)
    if not os.path.isdir(ancestor):
        raise OutputError(f"cannot create output folder {outdir}: {ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write output folder {outdir}: no write permission in {ancestor}")
    existing = [p for p in paths.values() if os.path.exists(p)]
    if existing and not overwrite:
        raise OutputError(f"{existing[0]} exists (use --overwrite to replace it)")
    return paths


def write_result(result: BakeResult, paths: dict[str, str], options: BakeOptions, timer: Timer,
                 high: Mesh | None = None) -> None:
    """Write maps and the report: all of them staged, then moved into place together, replacing
    the earlier bake in the folder (the files its report lists); nothing when this fails or is
    interrupted (staging.py)."""
    from .staging import Staging, previous_outputs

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
    for spec in requested(options):
        image = spec.encode(result.images[spec.channel], result.report, options)
        jobs.append(dict(path=paths[spec.stem], image=np.asarray(image, np.float32), bits=spec.bits(options),
                         linear=spec.linear, dither=spec.dither(options),
                         metadata=spec.metadata(result.report, options)))
    if options.mips:
        with timer.stage("mips"):
            jobs += _mip_jobs(result, paths, options)
    with timer.stage("write"):
        # files are encoded in parallel (OpenImageIO releases the GIL)
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max(1, len(jobs))) as pool:
            for f in [pool.submit(_write_job, dict(j)) for j in jobs]:
                f.result()
    if "low_glb" in paths:
        with timer.stage("write"):
            _write_low(result, paths, options)
    if "cage" in paths:
        from .export import save_cage

        with timer.stage("write"):
            save_cage(paths["cage"], result.low, result.cage)
    if "preview" in paths:
        with timer.stage("preview"):
            _write_preview(result, paths, high)
    result.report["timings"] = dict(timer.t)
    result.report["outputs"] = {k: os.path.basename(v) for k, v in paths.items()}
    write_json(paths["report"], result.report)


def _write_job(job: dict) -> None:
    from .imageio import write_mipmapped_exr

    levels = job.pop("levels", None)
    if levels is not None:
        job.pop("image")
        job.pop("dither", None)
        write_mipmapped_exr(job.pop("path"), levels, **job)
    else:
        write_image(job.pop("path"), job.pop("image"), **job)


def _mip_jobs(result: BakeResult, paths: dict[str, str], options: BakeOptions) -> list[dict]:
    """Build every map's chain (or take the rebaked levels) and describe the files to write."""
    from .mips import MipLevel, build_chain, padding_levels

    jobs = []
    levels_report = {}
    for spec in requested(options):
        if spec.mip is None:
            continue
        name = spec.stem
        if options.mip_mode == "rebake":
            # level 0 and the rebaked levels, each prepared as the chain would hold it
            chain = []
            for images, cov in [(result.images, result.coverage)] + (result.rebaked or []):
                data = np.asarray(spec.prepare(images[spec.channel], result.report, options), dtype=np.float32)
                chain.append(MipLevel(data=data if data.ndim == 3 else data[:, :, None], coverage=cov.astype(np.float32)))
        else:
            chain = build_chain(spec.prepare(result.images[spec.channel], result.report, options), result.coverage,
                                spec.mip, padding=options.padding, normal_variance=options.normal_variance)
        levels_report[name] = len(chain)
        encoded = [spec.finish(lvl.data, lvl.length, options) for lvl in chain]
        if options.mip_container == "exr":
            path = paths[f"{name}_mips"]
            jobs.append(dict(path=path, image=None, levels=encoded, bits="float" if spec.bits(options) == "float" else "half",
                             linear=spec.linear, metadata={"bakery:kind": name}))
        else:
            for i, data in enumerate(encoded[1:], start=1):
                jobs.append(dict(path=paths[f"{name}_mip{i}"], image=data, bits=spec.bits(options), linear=spec.linear,
                                 dither=spec.dither(options), metadata={"bakery:kind": name, "bakery:mip_level": i}))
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
    from .mips import linear_to_srgb
    from .preview.camera import orbit
    from .preview.render import Maps, RenderOptions, compare_sheet

    low = result.low
    cam = orbit(low.vertices[np.unique(low.faces)], 30.0, 20.0)
    maps = Maps(normal=result.normal, color=None if result.color is None else linear_to_srgb(result.color))
    mapped = None
    if result.report["rays"]["source"] == "smooth normals":
        # the mapped low displaced by its own height map, along the rays that measured it: the
        # silhouettes agree, and the heat map shows the map's error, not parallax
        from .preview.displace import auto_segments, displace

        n = auto_segments(low, result.height.shape, max_triangles=300_000)  # enough for a 640x480 sheet
        mapped, _ = displace(low, result.height, segments=n)
    sheet, stats = compare_sheet(high, low, maps, cam, RenderOptions(width=640, height=480, supersample=2),
                                 misses=result.coverage & ~result.hit, mapped=mapped)
    write_image(paths["preview"], sheet, bits=8, linear=False, dither=True)
    write_json(paths["preview_json"], stats)
    result.report["preview"] = stats


def _write_low(result: BakeResult, paths: dict[str, str], options: BakeOptions) -> None:
    """low.glb (TANGENT and the normal map embedded) and low.obj + low.mtl."""
    import tempfile

    from .export import save_glb, save_obj_with_material, split_for_tangents

    low = result.low
    png = None
    tangents = None
    mesh = low
    if result.normal is not None:
        mesh, tangents = split_for_tangents(low, result.tangent, result.sign)
        if options.format is not Format.EXR and options.convention is Convention.GL:
            with open(paths["normal"], "rb") as fh:
                png = fh.read()
        else:  # glTF wants an OpenGL-convention PNG: encode one for the GLB
            with tempfile.TemporaryDirectory(prefix="bakery-glb-") as tmp:
                p = os.path.join(tmp, "normal.png")
                write_image(p, encode_normal(result.normal, Convention.GL), bits=16, linear=True)
                with open(p, "rb") as fh:
                    png = fh.read()
    color_png = None
    if "color" in paths:
        with open(paths["color"], "rb") as fh:
            color_png = fh.read()
    save_glb(paths["low_glb"], mesh, tangents, png, color_png,
             extras={"bakery": {"conventions": result.report["conventions"]}})
    save_obj_with_material(paths["low_obj"], mesh, os.path.basename(paths["normal"]) if "normal" in paths else None,
                           os.path.basename(paths["color"]) if "color" in paths else None)


def write_json(path: str, data: dict) -> None:
    """Write JSON atomically (NaN and Inf refused)."""
    from .mesh import _atomic_write

    _atomic_write(path, [(json.dumps(data, indent=2, allow_nan=False) + "\n").encode()])

