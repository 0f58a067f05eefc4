"""The `bakery` command: bake, demo."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import sys
import time
import traceback

import click
import numpy as np

from .options import SectionedCommand, bake_options, low_options, set_verbose, verbose, verbose_option
from .progress import StageBars


def _keep_freed_memory() -> None:
    """Ask glibc to keep freed memory for reuse rather than hand it back to the kernel.

    A bake allocates and frees the same tile-sized arrays over and over; by default glibc
    serves arrays over its (adaptive) mmap threshold with fresh pages and trims freed ones, so
    every tile pays page faults again (measured: 270k faults and 1.5 s of system time at 2048^2,
    50k and 0.25 s with this). Peak memory stays what the largest tile needs. Not glibc: no-op.
    """
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return
    M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD = -1, -2, -3
    mallopt(M_MMAP_THRESHOLD, 32 << 20)  # glibc's largest allowed value
    mallopt(M_TRIM_THRESHOLD, 1 << 30)
    mallopt(M_TOP_PAD, 64 << 20)


def _fail(exc: BaseException, verbose: bool) -> None:
    """One line on stderr and exit 1 (traceback only with --verbose). A failure that follows an
    interruption (a library that swallowed it, then tripped over what it left half done) is the
    interruption."""
    from bakery import interrupts
    from bakery.errors import BakeryError

    if interrupts.received() is not None:
        raise interrupts.Interrupted(interrupts.received()) from exc

    if verbose:
        traceback.print_exception(exc, file=sys.stderr)
    if isinstance(exc, BakeryError):
        click.echo(f"bakery: error: {exc}", err=True)
    elif isinstance(exc, MemoryError):
        click.echo("bakery: error: out of memory (try a smaller --res or --supersample)", err=True)
    elif isinstance(exc, OSError):
        click.echo(f"bakery: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), err=True)
    else:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        click.echo(f"bakery: internal error: {type(exc).__name__}: {first} (run with --verbose for details)", err=True)
    sys.exit(1)


def _compile_note(bars) -> None:
    """On a terminal, say that the first preview compiles the rasterizer's loops (numba caches
    them on disk for every later run), before the wait."""
    if not bars.enabled:
        return
    from bakery.preview import jit

    if jit.cached() is False:
        click.echo("bakery: the first preview compiles its inner loops once (about 25 s); later runs start at "
                   "once", err=True)


def _command_line() -> list[str] | None:
    """The words of this run's command line (for the report), when run through the group."""
    ctx = click.get_current_context(silent=True)
    return ctx.find_root().meta.get("bakery.argv") if ctx is not None else None


def _summary(report: dict, outdir: str) -> str:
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


class _Group(click.Group):
    """The command group; it keeps the words of the command line for the report."""

    def parse_args(self, ctx, args):
        ctx.meta["bakery.argv"] = ["bakery", *args]
        return super().parse_args(ctx, args)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--verbose", is_flag=True, help="Show tracebacks and debug logging.")
@click.version_option(package_name="bakery")
def cli(verbose: bool) -> None:
    """bakery bakes texture maps (tangent-space normals, height, AO, light and the rest) from a
    high mesh onto a low-poly by ray casting, and previews them.

    Start with `bakery demo`: it bakes the built-in sample into bakery-demo/. Then
    `bakery bake HIGH --low LOW -o OUTDIR`; `bakery COMMAND --help` for each command."""
    set_verbose(verbose)
    _keep_freed_memory()
    logging.basicConfig(level=logging.DEBUG if verbose else logging.WARNING, format="%(name)s: %(message)s")


def _bake_options(res, maps, front, rear, supersample, padding, fmt, convention, color_source="auto",
                  color_frequency=4.0, color_amplitude=2.0, color_phase=0.0, seed=0, mips=False, mip_mode="filter",
                  mip_container="files", normal_variance=False, preview=False, ray_normals="smooth", write_cage=False,
                  match="auto", ao_rays=64, ao_distance=None, ao_include_low=False, lights=(), light_dirs=(), strict=False, name="",
                  high_normals="file", high_smooth_angle=40.0, high_normal_maps=True, curvature_scale=None,
                  id_source="auto", udim="auto", names="bakery", thickness_rays=None):
    from bakery.config import BakeOptions, ColorSource, Match, RayNormals, parse_light, parse_maps, parse_resolution
    from bakery.conventions import Convention, parse_distance
    from bakery.imageio import Format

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
        light_dirs=tuple(parse_light(t) for t in light_dirs), strict=strict, name=name or "",
        high_normals=high_normals, high_smooth_angle=high_smooth_angle, high_normal_maps=high_normal_maps,
        curvature_scale=curvature_scale, id_source=id_source, udim=udim, names=names, thickness_rays=thickness_rays,
    )


def _apply_quality(quality, option_kw, low_kw):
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


def _run_bake(high, low, outdir, overwrite, quiet, as_json, low_options=None, cage=None, quality=None,
              quality_record=None, config=None, **option_kw):
    from bakery.errors import BakeryError, OptionError
    from bakery.pipeline import bake_files

    if quality is not None and quality_record is None:
        quality_record = _apply_quality(quality, option_kw, {})
    try:
        options = _bake_options(**option_kw)
    except OptionError as exc:
        raise click.UsageError(str(exc)) from None
    bars = StageBars(enabled=not quiet)
    if options.preview:
        _compile_note(bars)
    try:
        report = bake_files(high, low, outdir, options, low_options=low_options, cage_path=cage, overwrite=overwrite,
                            progress=bars, quality=quality_record, command=_command_line())
    except (BakeryError, Exception) as exc:  # noqa: B014 - every failure becomes one line
        bars.close()
        _fail(exc, verbose())
    finally:
        bars.close()
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        click.echo(_summary(report, outdir), err=True)


@cli.command(cls=SectionedCommand, short_help='Bake maps of a high mesh onto a low (given, or made).')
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
    low_options, record = _resolve(low, cage, dict(faces=faces, ratio=ratio, order=order, uv_method=uv_method,
                                                   texels_per_unit=texels_per_unit, chart_padding=chart_padding,
                                                   uv_timeout=uv_timeout), kw)
    _run_bake(high, low, outdir, low_options=low_options, cage=cage, quality_record=record, **kw)


def _resolve(low, cage, low_kw, kw):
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
    record = _apply_quality(kw["quality"], kw, q) if kw["quality"] else None
    low_kw.update(ratio=q["ratio"], order=q["order"])
    try:
        low_options = LowOptions(faces=low_kw["faces"], ratio=low_kw["ratio"],
                                 order=Order(low_kw["order"] or "simplify-first"), uv=low_kw["uv_method"],
                                 texels_per_unit=low_kw["texels_per_unit"], chart_padding=low_kw["chart_padding"],
                                 uv_timeout=low_kw["uv_timeout"])
    except OptionError as exc:
        raise click.UsageError(str(exc)) from None
    return low_options, record


@cli.command("config", cls=SectionedCommand, short_help='Print the resolved settings of a bake as TOML.')
@click.option("--print", "do_print", is_flag=True, help="Write the resolved settings to standard output as TOML.")
@click.option("--low", type=click.Path(dir_okay=False), help="As for bake.")
@click.option("--cage", type=click.Path(dir_okay=False), help="As for bake.")
@click.option("-o", "--output", "outdir", type=click.Path(file_okay=False), help="As for bake.")
@low_options
@bake_options
def config_command(do_print, low, cage, outdir, faces, ratio, order, uv_method, texels_per_unit, chart_padding,
                   uv_timeout, **kw):
    """The full resolved settings of a `bakery bake` command line (defaults, --config file,
    --quality preset and flags, in that order of precedence) as TOML, to keep beside an asset and
    bake with: `bakery config --print --quality production --res 2048 > asset.toml`, then
    `bakery bake HIGH --config asset.toml`."""
    from .settings import dump

    if not do_print:
        raise click.UsageError("say what to do: bakery config --print [OPTIONS] writes the resolved settings")
    low_kw = dict(faces=faces, ratio=ratio, order=order, uv_method=uv_method, texels_per_unit=texels_per_unit,
                  chart_padding=chart_padding, uv_timeout=uv_timeout)
    quality = kw["quality"]
    _, record = _resolve(low, cage, low_kw, kw)
    if low is None:  # the generated low's resolved defaults
        low_kw["order"] = low_kw["order"] or "simplify-first"
        if low_kw["faces"] is None and low_kw["ratio"] is None:
            low_kw["ratio"] = 0.02
    try:
        from bakery.errors import OptionError

        _bake_options(**{k: v for k, v in kw.items() if k not in ("overwrite", "quiet", "as_json", "quality",
                                                                   "config")})
    except OptionError as exc:
        raise click.UsageError(str(exc)) from None
    values = dict(kw, **low_kw, low=low, cage=cage, outdir=outdir)
    values.pop("quality")
    header = "# bakery settings: bakery bake HIGH --config THIS.toml (flags given override them)"
    if quality:
        header += f"\n# resolved with --quality {quality}: " + (
            ", ".join(f"{k} = {v}" for k, v in record["set"].items()) or "every knob given")
    click.echo(dump(click.get_current_context().command, values, header=header), nl=False)


@cli.command(short_help='Bake the assets of a manifest, skipping up-to-date ones.')
@verbose_option
@click.argument("manifest", type=click.Path(dir_okay=False, exists=True))
@click.option("-j", "--jobs", type=click.IntRange(1, 256), default=os.cpu_count() or 1, show_default=True,
              help="Worker processes of the local cluster (each bake still uses its threads).")
@click.option("--scheduler", default=None,
              help="An existing Dask cluster's scheduler (tcp://HOST:PORT, from `dask scheduler`) instead of a "
                   "local one; its workers must see the same paths.")
@click.option("--keep-going/--stop-on-error", default=True, show_default=True,
              help="After an asset fails, bake the rest (default), or start no new asset.")
@click.option("--quiet", "-q", is_flag=True, help="No progress lines or summary.")
def batch(manifest, jobs, scheduler, keep_going, quiet):
    """Bake every asset of MANIFEST.toml, each one task on Dask distributed; skip the assets
    whose outputs are up to date. Writes MANIFEST.batch.json beside the manifest (each asset's
    status, time, warnings and error); exit 1 if any failed.

    Ctrl-C (or SIGTERM) stops the workers: the assets that finished are kept, those being baked
    are left unwritten, and the summary says which."""
    from bakery import batch as batch_mod
    from bakery.interrupts import Interrupted

    from . import manifest as manifest_mod

    try:
        assets = manifest_mod.load(manifest, bake)
    except click.BadParameter as exc:
        raise click.UsageError(exc.format_message()) from None
    echo = (lambda line: None) if quiet or not sys.stderr.isatty() else (lambda line: click.echo(line, err=True))
    bad = {a.name: manifest_mod.check(a, bake) for a in assets}
    runnable = [a for a in assets if bad[a.name] is None]
    t0 = time.perf_counter()
    stopped = None
    try:
        results = _simple_run(lambda: batch_mod.run(runnable, jobs=jobs, scheduler=scheduler, keep_going=keep_going,
                                                    echo=echo))
    except Interrupted as exc:
        stopped, results = exc, getattr(exc, "results", None) or []
    by_name = {r["name"]: r for r in results}
    for a in assets:
        if bad[a.name] is not None:
            by_name[a.name] = {"name": a.name, "status": "failed", "seconds": 0.0, "warnings": [],
                               "error": f"bad settings: {bad[a.name]}"}
    rows = [by_name.get(a.name) or {"name": a.name, "status": "not started", "seconds": 0.0, "warnings": [],
                                    "error": "the batch was interrupted"} for a in assets]
    statuses = ("baked", "up to date", "failed", "interrupted", "not started")
    summary = {"manifest": os.path.abspath(manifest), "scheduler": scheduler or f"local, {jobs} workers",
               "seconds": round(time.perf_counter() - t0, 3),
               "counts": {s: sum(r["status"] == s for r in rows) for s in statuses}, "assets": rows}
    from bakery.interrupts import deferred
    from bakery.outputs import write_json

    path = batch_mod.summary_path(manifest)
    with deferred():
        write_json(path, summary)
    c = summary["counts"]
    counts = ", ".join(f"{c[s]} {s}" for s in statuses if c[s] or s in ("baked", "up to date", "failed"))
    if stopped is not None:
        click.echo(f"bakery: interrupted: {counts}; the interrupted assets are unwritten; "
                   f"{os.path.basename(path)} beside the manifest", err=True)
        sys.exit(stopped.exit_code)
    if not quiet:
        click.echo("| asset | status | seconds | warnings | error |")
        click.echo("|---|---|---|---|---|")
        for r in rows:
            click.echo(f"| {r['name']} | {r['status']} | {r['seconds']:.1f} | {len(r['warnings'])} | {r['error'] or ''} |")
        for r in rows:
            for w in r["warnings"]:
                click.echo(f"{r['name']}: warning: {w}", err=True)
        click.echo(f"{counts} in {summary['seconds']:.1f} s; {os.path.basename(path)} beside the manifest", err=True)
    if c["failed"] or c["not started"] or c["interrupted"]:
        sys.exit(1)


@cli.command(short_help="Render a scene's six cube-map faces for reflections.")
@verbose_option
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "outdir", required=True, type=click.Path(file_okay=False),
              help="Folder for px.png nx.png py.png ny.png pz.png nz.png (what `preview --env` reads).")
@click.option("--at", help="Where the camera is, X,Y,Z (default: the centre of the excluded part, else of the scene).")
@click.option("--size", type=click.IntRange(1, 4096), default=128, show_default=True, help="Pixels per face side.")
@click.option("--exclude", help="A part of SCENE left out (the shiny object), by its name (OBJ object, glTF node).")
@click.option("--light", "lights", multiple=True,
              help="Point light X,Y,Z[,INTENSITY] (repeatable; default: unlit, the scene's colours as they are).")
@click.option("--supersample", type=click.IntRange(1, 8), default=2, show_default=True, help="K x K samples per pixel.")
@click.option("--overwrite", is_flag=True, help="Replace existing faces.")
@click.option("--quiet", "-q", is_flag=True, help="No summary.")
def envmap(scene, outdir, at, size, exclude, lights, supersample, overwrite, quiet):
    """Render SCENE's environment map: six 90-degree views from a point (camera at the centre of
    the excluded object), the cube faces `bakery preview --env DIR --reflect R` reflects."""
    from bakery.imageio import write_image
    from bakery.mesh import load_mesh
    from bakery.preview.envmap import FACE_NAMES
    from bakery.preview.envmap import envmap as make_envmap

    at_t = _triple(at) if at else None
    light_list = _point_lights(lights)

    def run():
        from bakery.errors import OutputError

        paths = [os.path.join(outdir, f"{n}.png") for n in FACE_NAMES]
        for p in paths:
            if os.path.exists(p) and not overwrite:
                raise OutputError(f"{p} exists (use --overwrite to replace it)")
        faces, info = make_envmap(load_mesh(scene, what="scene"), at=at_t, size=size, exclude=exclude,
                                  lights=tuple(light_list) or None, supersample=supersample)
        os.makedirs(outdir, exist_ok=True)
        for p, img in zip(paths, faces):
            write_image(p, img, bits=8, linear=False, dither=True)
        return paths, info

    paths, info = _simple_run(run)
    if not quiet:
        click.echo(f"wrote {len(paths)} faces of {size}x{size} seen from {tuple(round(x, 4) for x in info['at'])} "
                   f"to {outdir}", err=True)


@cli.command(cls=SectionedCommand, short_help='Start here: bake and preview the built-in sample.')
@click.argument("outdir", type=click.Path(file_okay=False), default="bakery-demo", required=False)
@bake_options(demo=True)
def demo(outdir, **kw):
    """Start here: write the built-in sample scene (a noise-displaced sphere over its low-poly) to
    OUTDIR/scene (default bakery-demo), bake it, and render its compare sheet (preview.png).

    Running it again replaces the earlier demo in OUTDIR; anything else there is replaced only
    with --overwrite."""
    from bakery.errors import BakeryError
    from bakery.samples import remove_made, write_demo_scene

    if not kw["overwrite"] and _is_demo(os.path.join(outdir, f"{kw['name']}_report.json" if kw["name"] else
                                                   "report.json")):
        kw["overwrite"] = True  # an earlier demo's outputs, listed by its report
    made, fresh = [], not os.path.exists(outdir)
    try:
        try:
            high, low, made = write_demo_scene(os.path.join(outdir, "scene"), overwrite=kw["overwrite"])
        except (BakeryError, Exception) as exc:  # noqa: B014
            _fail(exc, verbose())
        kw["preview"] = True  # the demo always shows its compare sheet
        _run_bake(high, low, outdir, **kw)
    except BaseException:
        remove_made(made)  # a demo that did not finish leaves no scene of its own behind
        if fresh:
            with contextlib.suppress(OSError):
                os.rmdir(outdir)
        raise
    if not kw["quiet"] and not kw["as_json"]:
        click.echo(f"scene: {high} (high), {low} (low); maps, report.json and preview.png (high | low / "
                   f"low with its maps | normal-angle heat map) in {outdir}", err=True)


def _is_demo(report_path: str) -> bool:
    """The report is an earlier `bakery demo`'s."""
    try:
        with open(report_path) as fh:
            command = json.load(fh).get("bakery", {}).get("command") or []
    except (OSError, ValueError, AttributeError):
        return False
    return next((w for w in command[1:] if not w.startswith("-")), None) == "demo"


@cli.command(short_help='Measure every speed/accuracy knob; print the table.')
@verbose_option
@click.option("-o", "--output", "outdir", default="bakery-bench", show_default=True, type=click.Path(file_okay=False),
              help="Folder for trade.csv and trade.png.")
@click.option("--quick", is_flag=True, help="A small grid (under a minute): what the tests run.")
@click.option("--quiet", "-q", is_flag=True, help="No progress lines or table.")
def bench(outdir, quick, quiet):
    """Measure the speed/accuracy trade of every knob that trades (resolution, --supersample,
    --mip-mode, --ray-normals, --ao-rays, --ratio, --order) on scenes with known answers: prints
    a table, writes trade.csv and (with matplotlib: pip install 'bakery[plot]') trade.png."""
    from bakery import bench as bench_mod

    echo = (lambda *_: None) if quiet else (lambda line: click.echo(line, err=True))
    rows = _simple_run(lambda: bench_mod.run(outdir, quick=quick, echo=echo))
    if not quiet:
        click.echo(bench_mod.table(rows))
        png = os.path.join(outdir, "trade.png")
        click.echo(f"wrote {os.path.join(outdir, 'trade.csv')}" + (f" and {png}" if os.path.exists(png) else
                   " (no trade.png: pip install 'bakery[plot]' for the plot)"), err=True)


def _simple_run(fn, quiet_ok=True):
    """Run a library call and map failures to one line and exit 1."""
    try:
        return fn()
    except click.exceptions.Exit:
        raise
    except (Exception,) as exc:  # noqa: B014
        _fail(exc, verbose())


@cli.command(short_help="Write a map's mip chain, averaged by its kind.")
@verbose_option
@click.argument("map_path", metavar="MAP", type=click.Path(dir_okay=False))
@click.option("--kind", type=click.Choice(["normal", "height", "color", "bump"]), required=True,
              help="What the map holds: it decides how levels are averaged.")
@click.option("-o", "--output", "outdir", required=True, type=click.Path(file_okay=False), help="Output folder.")
@click.option("--container", type=click.Choice(["files", "exr"]), default="files", show_default=True,
              help="One file per level (NAME_mip0 ... ), or one mipmapped EXR (NAME_mips.exr).")
@click.option("--normal-variance", is_flag=True, help="Normal maps: keep each level's |mean n| in the alpha channel.")
@click.option("--convention", type=click.Choice(["gl", "dx"]), default="gl", show_default=True,
              help="Green convention of a normal map.")
@click.option("--padding", type=click.IntRange(0, 4096), default=16, show_default=True,
              help="Texels of padding around covered texels at every level (coverage from the alpha channel).")
@click.option("--overwrite", is_flag=True, help="Replace existing output files.")
@click.option("--quiet", "-q", is_flag=True, help="No summary.")
def mips(map_path, kind, outdir, container, normal_variance, convention, padding, overwrite, quiet):
    """Write the mip chain of MAP, down to 1x1, averaged the right way for its KIND.

    An alpha channel, when present, is the coverage: texels with alpha 0 are outside the charts
    and never bleed into them."""
    from bakery.conventions import Convention
    from bakery.mipfiles import write_mips

    written = _simple_run(lambda: write_mips(map_path, kind, outdir, container=container, normal_variance=normal_variance,
                                             convention=Convention(convention), padding=padding, overwrite=overwrite))
    if not quiet:
        click.echo(f"wrote {len(written)} file(s) to {outdir}", err=True)


@cli.command(short_help='Make a normal map from a height image.')
@verbose_option
@click.argument("height_path", metavar="HEIGHT", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out", required=True, type=click.Path(dir_okay=False),
              help="Normal map to write (.png 16-bit, or .exr).")
@click.option("--kernel", type=click.Choice(["central", "sobel", "scharr"]), default="central", show_default=True,
              help="Finite-difference kernel.")
@click.option("--strength", type=float, default=1.0, show_default=True, help="Height scale (world units per height unit).")
@click.option("--world-size", type=click.FloatRange(0, None, min_open=True), default=1.0, show_default=True,
              help="World units spanned by the image width (sets the texel spacing).")
@click.option("--wrap", is_flag=True, help="The height tiles: differences wrap around the borders.")
@click.option("--convention", type=click.Choice(["gl", "dx"]), default="gl", show_default=True, help="Green up or down.")
@click.option("--overwrite", is_flag=True, help="Replace an existing output file.")
def height2normal(height_path, out, kernel, strength, world_size, wrap, convention, overwrite):
    """A tangent-space normal map from a height image by finite differences, in world units."""
    from bakery.mipfiles import height_file_to_normal

    _simple_run(lambda: height_file_to_normal(height_path, out, kernel=kernel, strength=strength,
                                              world_size=world_size, wrap=wrap, convention=convention,
                                              overwrite=overwrite))


def _point_lights(specs) -> list:
    """--light X,Y,Z[,INTENSITY] options of the preview commands as shade.Light."""
    from bakery.preview.shade import Light

    out = []
    for spec in specs:
        try:
            vals = [float(x) for x in spec.split(",")]
            assert len(vals) in (3, 4)
        except (ValueError, AssertionError):
            raise click.UsageError(f"--light is X,Y,Z[,INTENSITY], got {spec!r}") from None
        out.append(Light(tuple(vals[:3]), vals[3] if len(vals) == 4 else 1.0))
    return out


def _triple(text):
    if text is None:
        return None
    try:
        vals = [float(x) for x in str(text).split(",")]
    except ValueError:
        raise click.BadParameter(f"expected X,Y,Z, got {text!r}") from None
    if len(vals) != 3:
        raise click.BadParameter(f"expected X,Y,Z, got {text!r}")
    return tuple(vals)


@cli.command(short_help='Render a mesh with its maps (software rasterizer).')
@verbose_option
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out", required=True, type=click.Path(),
              help="Image to write (.png; .exr with --aov), or a folder: FOLDER/preview.png (preview.exr with --aov).")
@click.option("--normal", "normal_map", type=click.Path(dir_okay=False), help="Tangent-space normal map.")
@click.option("--bump", "bump_map", type=click.Path(dir_okay=False), help="Bump (height) map.")
@click.option("--bump-scale", type=float, default=1.0, show_default=True,
              help="Multiplies the bump heights (on top of bakery's scale metadata).")
@click.option("--color", "color_map", type=click.Path(dir_okay=False), help="Colour map (sRGB).")
@click.option("--ao", "ao_map", type=click.Path(dir_okay=False), help="Ambient-occlusion map: scales the ambient term.")
@click.option("--light-map", "light_map", type=click.Path(dir_okay=False),
              help="Light map (bakery's light.exr): replaces the lights' diffuse term.")
@click.option("--high", type=click.Path(dir_okay=False), help="The high mesh, for --compare.")
@click.option("--size", default="1024x768", show_default=True, help="Image size WxH.")
@click.option("--supersample", type=click.IntRange(1, 8), default=1, show_default=True, help="Antialiasing: K x K samples per pixel.")
@click.option("--filter", "filt", type=click.Choice(["nearest", "bilinear", "trilinear"]), default="trilinear",
              show_default=True, help="Texture filtering.")
@click.option("--eye", help="Camera position X,Y,Z.")
@click.option("--target", help="Point looked at X,Y,Z (default: the mesh's centre).")
@click.option("--up", help="Up direction X,Y,Z.")
@click.option("--fov", type=click.FloatRange(1, 170), default=35.0, show_default=True, help="Vertical field of view, degrees.")
@click.option("--view", help="Orbit view AZ,EL in degrees around the mesh (default 30,20).")
@click.option("--turntable", type=click.IntRange(0, 720), default=0, help="Render N frames around the mesh: OUT_000.png ...")
@click.option("--light", "lights", multiple=True, help="Point light X,Y,Z[,INTENSITY] (repeatable; default: a key light).")
@click.option("--aov", type=click.Choice(["normal", "depth", "uv", "mip-level"]),
              help="Write this per-pixel quantity as float EXR instead of the image (alpha = coverage).")
@click.option("--compare", is_flag=True, help="A sheet: high, low, low with maps, and the normal-angle heat map, plus OUT.json.")
@click.option("--displace", "displace_map", type=click.Path(dir_okay=False),
              help="Height map (height.exr, mesh units; or a bump PNG): tessellate the mesh and move it along its "
                   "smooth normals by the height, so its silhouette is the high's (--compare then shows the map's "
                   "own error, not parallax).")
@click.option("--tessellate", default="auto", show_default=True,
              help="With --displace: segments per triangle edge (N: N^2 triangles each), or auto (edges of about a "
                   "texel of the height map, at most 4M triangles).")
@click.option("--displace-scale", type=float, default=1.0, show_default=True, help="With --displace: height factor.")
@click.option("--env", help="Reflections from a cube map: 'sky' (procedural) or a folder with px nx py ny pz nz images.")
@click.option("--reflect", type=click.FloatRange(0, 1), default=0.3, show_default=True, help="Weight of the reflection with --env.")
@click.option("--cull", is_flag=True, help="Skip back-facing triangles.")
@click.option("--unlit", is_flag=True, help="Colour only, no lighting.")
@click.option("--convention", type=click.Choice(["gl", "dx"]), default="gl", show_default=True, help="Normal map green.")
@click.option("--overwrite", is_flag=True, help="Replace existing outputs.")
@click.option("--quiet", "-q", is_flag=True, help="No summary.")
def preview(mesh, out, normal_map, bump_map, bump_scale, color_map, ao_map, light_map, high, size, supersample, filt,
            eye, target, up, fov,
            view, turntable, lights, aov, compare, displace_map, tessellate, displace_scale, env, reflect, cull, unlit,
            convention, overwrite, quiet):
    """Render MESH with its maps with bakery's own software rasterizer."""
    from bakery.config import parse_resolution
    from bakery.conventions import Convention
    from bakery.errors import OptionError
    from bakery.preview.files import load_maps, preview_files
    from bakery.preview.render import RenderOptions
    from bakery.preview.shade import Material

    try:
        w, h = parse_resolution(size)
    except OptionError as exc:
        raise click.UsageError(str(exc)) from None
    if eye is None and (target is not None or up is not None):
        raise click.UsageError("--target and --up go with --eye")
    if eye is not None and view is not None:
        raise click.UsageError("give --eye/--target/--up or --view, not both")
    light_list = _point_lights(lights)
    if tessellate == "auto":
        tess = "auto"
    else:
        try:
            tess = int(tessellate)
            assert 1 <= tess <= 256
        except (ValueError, AssertionError):
            raise click.UsageError(f"--tessellate is N (1..256) or auto, got {tessellate!r}") from None
    if displace_map is None and (tessellate != "auto" or displace_scale != 1.0):
        raise click.UsageError("--tessellate and --displace-scale go with --displace")
    view_t = None
    if view is not None:
        try:
            az, el = (float(x) for x in view.split(","))
        except ValueError:
            raise click.UsageError(f"--view is AZ,EL, got {view!r}") from None
        view_t = (az, el)

    if os.path.isdir(out) or out.endswith(("/", os.sep)):
        out = os.path.join(out, "preview.exr" if aov else "preview.png")

    def run():
        env_faces = None
        if env == "sky":
            env_faces = "sky"
        elif env:
            from bakery.imageio import read_image
            from bakery.mips import srgb_to_linear

            names = ["px", "nx", "py", "ny", "pz", "nz"]
            env_faces = []
            for n in names:
                found = [f for f in os.listdir(env) if os.path.splitext(f)[0] == n] if os.path.isdir(env) else []
                if not found:
                    raise OptionError(f"--env {env}: needs images named px nx py ny pz nz")
                env_faces.append(srgb_to_linear(read_image(os.path.join(env, found[0]))[0][:, :, :3]).astype(np.float32))
        opts = RenderOptions(width=w, height=h, supersample=supersample, filter=filt, cull_backfaces=cull, lit=not unlit,
                             env=env_faces, lights=tuple(light_list) or None,
                             material=Material(reflect=reflect if env else 0.0))
        maps = load_maps(normal_map, bump_map, color_map, convention=Convention(convention), bump_scale=bump_scale,
                         ao=ao_map, light=light_map)
        cam = dict(eye=_triple(eye), target=_triple(target), up=_triple(up), fov=fov, view=view_t)
        return preview_files(mesh, out, maps=maps, high_path=high, options=opts, camera_args=cam, aov=aov,
                             compare=compare, turntable=turntable, overwrite=overwrite, displace=displace_map,
                             tessellate=tess, displace_scale=displace_scale)

    _compile_note(StageBars(enabled=not quiet))
    try:
        summary = run()
    except OptionError as exc:
        raise click.UsageError(str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - every failure becomes one line
        _fail(exc, verbose())
    if not quiet:
        if "stats" in summary:
            s, f = summary["stats"]["angle_deg"], summary["stats"]["flat"]["angle_deg"]
            first = " (the first view)" if len(summary.get("sheets", [])) > 1 else ""
            click.echo(f"normal angle to the high{first}: mean {s['mean']:.3f} median {s['median']:.3f} p95 {s['p95']:.3f} "
                       f"p99 {s['p99']:.3f} max {s['max']:.2f} deg over {summary['stats']['pixels']} pixels "
                       f"(flat map: mean {f['mean']:.3f}, p99 {f['p99']:.3f})", err=True)
        click.echo("wrote " + ", ".join(summary["outputs"]), err=True)


def main() -> None:
    """The `bakery` command. A run that ends with only the main thread left ends the process
    at once, with its streams flushed: every output is already in place (written to a temporary
    file and renamed), and the interpreter's teardown would only unload the compiled loops, about
    0.16 s of a preview's two seconds."""
    from bakery import interrupts

    from .entry import install_interrupts, interrupted

    install_interrupts()
    try:
        cli(prog_name="bakery")
        code = 0
    except SystemExit as exc:
        if exc.code is not None and not isinstance(exc.code, int):
            raise
        code = exc.code or 0
    except interrupts.Interrupted as exc:
        code = interrupted(exc)
    import threading

    if threading.active_count() > 1:  # somebody else's threads (a Dask client): a normal exit
        sys.exit(code)
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


if __name__ == "__main__":
    main()
