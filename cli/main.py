"""The `bakery` command: bake, demo."""

from __future__ import annotations

import json
import logging
import os
import sys
import traceback

import click

from .progress import StageBars


class _Ctx:
    verbose = False


def _fail(exc: BaseException, verbose: bool) -> None:
    """One line on stderr and exit 1 (traceback only with --verbose)."""
    from bakery.errors import BakeryError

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


def _summary(report: dict, outdir: str) -> str:
    c = report["counts"]
    total = sum(report["timings"].values())
    lines = [
        f"baked {c['texels']} texels ({c['samples']} samples, {c['rays']} rays) in {total:.2f}s -> {outdir}",
        f"  misses {c['misses']}, back-face hits {c['backface_hits']}, degenerate triangles {c['degenerate_triangles']}",
        f"  height {report['height']['min']:.6g} .. {report['height']['max']:.6g} mesh units",
    ]
    lines += [f"  warning: {w}" for w in report["warnings"]]
    return "\n".join(lines)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--verbose", is_flag=True, help="Show tracebacks and debug logging.")
@click.version_option(package_name="bakery")
def cli(verbose: bool) -> None:
    """bakery: bake tangent-space normal and height maps from a high mesh onto a low mesh."""
    _Ctx.verbose = verbose
    logging.basicConfig(level=logging.DEBUG if verbose else logging.WARNING, format="%(name)s: %(message)s")


def _bake_options(res, maps, front, rear, supersample, padding, fmt, convention, color_source="auto",
                  color_frequency=4.0, color_amplitude=2.0, color_phase=0.0, seed=0, mips=False, mip_mode="filter",
                  mip_container="files", normal_variance=False):
    from bakery.config import BakeOptions, ColorSource, parse_maps, parse_resolution
    from bakery.conventions import Convention, parse_distance
    from bakery.imageio import Format

    w, h = parse_resolution(res)
    return BakeOptions(
        width=w, height=h, maps=parse_maps(maps),
        front=None if front is None else parse_distance(front), rear=None if rear is None else parse_distance(rear),
        supersample=supersample, padding=padding, format=Format(fmt), convention=Convention(convention),
        color_source=ColorSource(color_source), color_frequency=color_frequency, color_amplitude=color_amplitude,
        color_phase=color_phase, seed=seed, mips=mips, mip_mode=mip_mode, mip_container=mip_container,
        normal_variance=normal_variance,
    )


def bake_options(f):
    """The options `bake` and `demo` share."""
    decorators = [
        click.option("--res", default="1024", show_default=True, help="Map size: N or WxH texels."),
        click.option("--maps", default="normal,height", show_default=True,
                     help="Comma-separated maps: normal, height, bump, color."),
        click.option("--front", default=None,
                     help="Search distance outside the low surface: mesh units, or N% / Nd of the high's bounding-box "
                          "diagonal. Default: measured from the low-to-high deviation."),
        click.option("--rear", default=None, help="Search distance inside the low surface (same units and default)."),
        click.option("--supersample", type=click.IntRange(1, 16), default=1, show_default=True,
                     help="K: K x K samples per texel, averaged as vectors."),
        click.option("--padding", type=click.IntRange(0, 4096), default=16, show_default=True,
                     help="Texels of edge padding around charts."),
        click.option("--format", "fmt", type=click.Choice(["png16", "png8", "exr"]), default="png16", show_default=True,
                     help="Normal-map file: 16-bit PNG, dithered 8-bit PNG, or half-float EXR."),
        click.option("--convention", type=click.Choice(["gl", "dx"]), default="gl", show_default=True,
                     help="Green up (OpenGL, Blender, glTF, Unity) or down (DirectX, Unreal)."),
        click.option("--color-source", type=click.Choice(["auto", "texture", "vertex", "perlin", "turbulence", "marble",
                                                          "wood"]), default="auto", show_default=True,
                     help="Colour map source: the high's texture or vertex colours (auto), or a solid texture."),
        click.option("--color-frequency", type=float, default=4.0, show_default=True,
                     help="Solid texture frequency, cycles per mesh unit."),
        click.option("--color-amplitude", type=float, default=2.0, show_default=True,
                     help="Solid texture noise amplitude (marble veins, wood ring wobble)."),
        click.option("--color-phase", type=float, default=0.0, show_default=True, help="Solid texture phase, radians."),
        click.option("--seed", type=int, default=0, show_default=True, help="Noise seed of the solid textures."),
        click.option("--mips", is_flag=True, help="Write every map's mip chain down to 1x1."),
        click.option("--mip-mode", type=click.Choice(["filter", "rebake"]), default="filter", show_default=True,
                     help="Filter each level from the one above, or ray-cast it anew."),
        click.option("--container", "mip_container", type=click.Choice(["files", "exr"]), default="files",
                     show_default=True, help="Mips as one file per level, or one mipmapped EXR per map."),
        click.option("--normal-variance", is_flag=True,
                     help="Keep each normal mip level's lost length |mean n| (Toksvig) in the alpha channel."),
        click.option("--overwrite", is_flag=True, help="Replace existing output files."),
        click.option("--quiet", "-q", is_flag=True, help="No progress bars or summary."),
        click.option("--json", "as_json", is_flag=True, help="Print the report as JSON on stdout."),
    ]
    for d in reversed(decorators):
        f = d(f)
    return f


def _run_bake(high, low, outdir, overwrite, quiet, as_json, low_options=None, **option_kw):
    from bakery.errors import BakeryError, OptionError
    from bakery.pipeline import bake_files

    try:
        options = _bake_options(**option_kw)
    except OptionError as exc:
        raise click.UsageError(str(exc)) from None
    bars = StageBars(enabled=not quiet)
    try:
        report = bake_files(high, low, outdir, options, low_options=low_options, overwrite=overwrite, progress=bars)
    except (BakeryError, Exception) as exc:  # noqa: B014 - every failure becomes one line
        bars.close()
        _fail(exc, _Ctx.verbose)
    bars.close()
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        click.echo(_summary(report, outdir), err=True)


@cli.command()
@click.argument("high", type=click.Path(dir_okay=False))
@click.option("--low", type=click.Path(dir_okay=False),
              help="The low-poly to bake onto (its UVs are used; one without UVs is unwrapped). "
                   "Without --low, bakery makes the low from HIGH.")
@click.option("-o", "--output", "outdir", required=True, type=click.Path(file_okay=False), help="Output folder.")
@click.option("--faces", type=click.IntRange(4, None), help="Triangles of the generated low (without --low).")
@click.option("--ratio", type=click.FloatRange(0, 1, min_open=True),
              help="Triangles of the generated low as a fraction of HIGH's (default 0.02; without --low).")
@click.option("--order", type=click.Choice(["simplify-first", "uv-first"]), default=None,
              help="simplify-first (default, fast): decimate, then unwrap the low; uv-first: unwrap HIGH, then "
                   "UV-preserving decimation (without --low).")
@click.option("--uv", "uv_method", type=click.Choice(["xatlas", "planar", "cylindrical", "spherical", "box"]),
              default="xatlas", show_default=True, help="How a low without UVs gets them.")
@click.option("--texels-per-unit", type=click.FloatRange(0, None), default=0.0,
              help="xatlas texel density, texels per mesh unit (0: chosen from --res).")
@click.option("--chart-padding", type=click.IntRange(0, 256), default=4, show_default=True,
              help="Texels between charts in the atlas.")
@click.option("--uv-timeout", type=click.FloatRange(1, None), default=600.0, show_default=True,
              help="Seconds xatlas may run before the box-projection fallback is used.")
@bake_options
def bake(high, low, outdir, faces, ratio, order, uv_method, texels_per_unit, chart_padding, uv_timeout, **kw):
    """Bake normal and height maps of HIGH onto the UVs of --low, or onto a low bakery makes."""
    from bakery.config import LowOptions, Order
    from bakery.errors import OptionError

    if low is not None and (faces is not None or ratio is not None or order is not None):
        raise click.UsageError("--faces, --ratio and --order apply only when bakery makes the low (no --low)")
    try:
        low_options = LowOptions(faces=faces, ratio=ratio, order=Order(order or "simplify-first"), uv=uv_method,
                                 texels_per_unit=texels_per_unit, chart_padding=chart_padding, uv_timeout=uv_timeout)
    except OptionError as exc:
        raise click.UsageError(str(exc)) from None
    _run_bake(high, low, outdir, low_options=low_options, **kw)


@cli.command()
@click.argument("outdir", type=click.Path(file_okay=False))
@bake_options
def demo(outdir, **kw):
    """Generate the built-in sample scene (a noise-displaced sphere over its low-poly) in OUTDIR/scene and bake it."""
    from bakery.errors import BakeryError
    from bakery.samples import write_demo_scene

    try:
        high, low = write_demo_scene(os.path.join(outdir, "scene"), overwrite=kw["overwrite"])
    except (BakeryError, Exception) as exc:  # noqa: B014
        _fail(exc, _Ctx.verbose)
    _run_bake(high, low, outdir, **kw)
    if not kw["quiet"] and not kw["as_json"]:
        click.echo(f"scene: {high} (high), {low} (low); maps and report.json in {outdir}", err=True)


def _simple_run(fn, quiet_ok=True):
    """Run a library call and map failures to one line and exit 1."""
    try:
        return fn()
    except click.exceptions.Exit:
        raise
    except (Exception,) as exc:  # noqa: B014
        _fail(exc, _Ctx.verbose)


@cli.command()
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


@cli.command()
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


def main() -> None:
    cli(prog_name="bakery")


if __name__ == "__main__":
    main()
