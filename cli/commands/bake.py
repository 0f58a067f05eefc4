"""`bakery bake`: the maps of a high mesh baked onto a low (given, or made); the options and summary `demo` and `config` share."""

from __future__ import annotations

import json
import os

import click

from cli.common import command_line, compile_note, run_with_bars
from cli.options import SectionedCommand, bake_options, low_options
from cli.progress import StageBars


def bake_options_from(res, maps, front, rear, supersample, padding, fmt, convention, color_source="auto",
                  color_frequency=4.0, color_amplitude=2.0, color_phase=0.0, seed=0, mips=False, mip_mode="filter",
                  mip_container="files", normal_variance=False, preview=False, ray_normals="smooth", write_cage=False,
                  match="auto", ao_rays=64, ao_distance=None, ao_include_low=False, lights=(), light_dirs=(), bounces=0, strict=False, name="",
                  high_normals="file", high_smooth_angle=40.0, high_normal_maps=True, curvature_scale=None,
                  id_source="auto", udim="auto", names="bakery", thickness_rays=None, uv_set=None):
    from bakery.config import BakeOptions, ColorSource, Match, RayNormals, parse_light, parse_maps, parse_resolution
    from bakery.conventions import Convention, parse_distance
    from bakery.io.imageio import Format

    w, h = parse_resolution(res)
    return BakeOptions(
        width=w, height=h, maps=parse_maps(maps),
        front=None if front is None else parse_distance(front), rear=None if rear is None else parse_distance(rear),
        supersample=supersample, padding=padding, format=Format(fmt), convention=Convention(convention),
        color_source=ColorSource(color_source), color_frequency=color_frequency, color_amplitude=color_amplitude,
        color_phase=color_phase, seed=seed, mips=mips, mip_mode=mip_mode, mip_container=mip_container,
        normal_variance=normal_variance, preview=preview, ray_normals=RayNormals(ray_normals), write_cage=write_cage,
        match=Match(match), ao_rays=ao_rays, ao_distance=None if ao_distance is None else parse_distance(ao_distance),
        ao_include_low=ao_include_low, lights=tuple(parse_light(t) for t in lights),
        light_dirs=tuple(parse_light(t) for t in light_dirs), bounces=bounces, strict=strict, name=name or "",
        high_normals=high_normals, high_smooth_angle=high_smooth_angle, high_normal_maps=high_normal_maps,
        curvature_scale=curvature_scale, id_source=id_source, udim=udim, names=names, thickness_rays=thickness_rays,
        uv_set=uv_set,
    )


def apply_quality(quality, option_kw, low_kw):
    """Fill the knobs the command line left at their defaults from the --quality preset: returns
    the report's record of it (None without one). option_kw / low_kw are updated in place."""
    from bakery.presets import resolve

    ctx = click.get_current_context()
    given = {k: ctx.get_parameter_source(k) not in (click.core.ParameterSource.DEFAULT, None)
             for k in ("supersample", "ao_rays", "mip_mode", "ray_normals")}
    given.update({k: low_kw.get(k) is not None for k in ("ratio", "order", "faces")})
    apply, record = resolve(quality, given, makes_low=low_kw.get("makes_low", False))
    for k, v in apply.items():
        (low_kw if k in ("ratio", "order") else option_kw)[k] = v
    return record


def run_bake(high, low, outdir, overwrite, quiet, as_json, low_options=None, cage=None, quality=None,
              quality_record=None, config=None, **option_kw):
    from bakery.errors import OptionError
    from bakery.pipeline import bake_files

    if quality is not None and quality_record is None:
        quality_record = apply_quality(quality, option_kw, {})
    try:
        options = bake_options_from(**option_kw)
    except OptionError as exc:
        raise click.UsageError(str(exc)) from None
    bars = StageBars(enabled=not quiet)
    if options.preview:
        compile_note(bars)
    report = run_with_bars(bars, lambda: bake_files(high, low, outdir, options, low_options=low_options, cage_path=cage,
                                                    overwrite=overwrite, progress=bars, quality=quality_record,
                                                    command=command_line()))
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        click.echo(summary(report, outdir), err=True)


@click.command(cls=SectionedCommand, short_help='Bake maps of a high mesh onto a low (given, or made).')
@click.argument("high", type=click.Path(dir_okay=False))
@click.option("--low", type=click.Path(dir_okay=False),
              help="The low-poly to bake onto (its UVs are used; one without UVs is unwrapped). "
                   "Without --low, bakery makes the low from HIGH.")
@click.option("--cage", type=click.Path(dir_okay=False),
              help="A cage: the low with its vertices moved (the same faces, corners and order). Rays start at the "
                   "cage and run towards and past the low, up to --rear; --front is ignored.")
@click.option("-o", "--output", "outdir", required=True, type=click.Path(file_okay=False), help="Output folder.")
@low_options
@bake_options
def bake(high, low, cage, outdir, faces, ratio, order, uv_method, texels_per_unit, chart_padding, uv_timeout, **kw):
    """Bake maps of HIGH (OBJ, GLB/glTF, PLY) onto the UVs of --low, or onto a low bakery makes
    from HIGH. Writes the maps, report.json (settings, timings, counts, warnings) and, when
    bakery made the low, low.glb and low.obj, into OUTDIR: all of them, or nothing.

    Distances (--front, --rear, --ao-distance) are in mesh units (0.05), or a fraction
    of the high's bounding-box diagonal with % or d (2%, 0.02d)."""
    low_options, record = resolve(low, cage, dict(faces=faces, ratio=ratio, order=order, uv_method=uv_method,
                                                   texels_per_unit=texels_per_unit, chart_padding=chart_padding,
                                                   uv_timeout=uv_timeout), kw)
    run_bake(high, low, outdir, low_options=low_options, cage=cage, quality_record=record, **kw)


def resolve(low, cage, low_kw, kw):
    """Check the low options against --low / --cage and fill --quality's knobs (kw and low_kw
    updated in place): (LowOptions, the preset's record or None)."""
    from bakery.config import LowOptions, Order
    from bakery.errors import OptionError

    if low is not None:
        ctx = click.get_current_context()
        for k in ("faces", "ratio", "order"):
            if low_kw[k] is not None and ctx.get_parameter_source(k) is click.core.ParameterSource.COMMANDLINE:
                raise click.UsageError("--faces, --ratio and --order apply only when bakery makes the low (no --low)")
            low_kw[k] = None  # a settings file's [low] table is for a generated low
    if cage is not None and low is None:
        raise click.UsageError("--cage needs --low: a cage is the low with its vertices moved")
    q = {"ratio": low_kw["ratio"], "order": low_kw["order"], "faces": low_kw["faces"], "makes_low": low is None}
    record = apply_quality(kw["quality"], kw, q) if kw["quality"] else None
    low_kw.update(ratio=q["ratio"], order=q["order"])
    try:
        low_options = LowOptions(faces=low_kw["faces"], ratio=low_kw["ratio"],
                                 order=Order(low_kw["order"] or "simplify-first"), uv=low_kw["uv_method"],
                                 texels_per_unit=low_kw["texels_per_unit"], chart_padding=low_kw["chart_padding"],
                                 uv_timeout=low_kw["uv_timeout"])
    except OptionError as exc:
        raise click.UsageError(str(exc)) from None
    return low_options, record

def summary(report: dict, outdir: str) -> str:
    c = report["counts"]
    t = report["timings"]
    bake_s = sum(v for k, v in t.items() if k != "preview")
    extra = f", preview {t['preview']:.2f} s" if "preview" in t else ""
    lines = [
        f"baked {c['texels']:,} texels ({c['samples']:,} samples, {c['rays']:,} rays) in {bake_s:.2f} s{extra} -> {outdir}",
        f"  misses {c['misses']}, back-face hits {c['backface_hits']}, degenerate triangles {c['degenerate_triangles']}",
        f"  height {report['height']['min']:.6g} .. {report['height']['max']:.6g} mesh units",
    ]
    rays = report.get("rays", {})
    if rays.get("source"):
        split = f" ({rays['split_corners']} corners on hard edges)" if rays.get("split_corners") else ""
        lines.append(f"  rays along the {rays['source']}{split}" if rays["source"] != "cage" else "  rays from the cage")
    uv = report.get("uv")
    outs = report.get("outputs", {})
    if "low_glb" in outs:
        made = (f"made by bakery: {c['low_triangles']:,} triangles, {uv['chart_count']} charts" if uv
                else f"{c['low_triangles']:,} triangles, with the normals the maps were baked for")
        lines.append(f"  low ({made}) -> {os.path.join(outdir, outs['low_glb'])}, "
                     f"{os.path.join(outdir, outs['low_obj'])}")
    parts = report.get("parts", {})
    if parts.get("pairs"):
        lines.append("  parts matched by name: " + ", ".join(
            f"{p['low'] or '(unnamed)'} <- {', '.join(p['high']) if isinstance(p['high'], list) else p['high']}"
            for p in parts["pairs"]))
    lines += [f"  warning: {w}" for w in report["warnings"]]
    return "\n".join(lines)
