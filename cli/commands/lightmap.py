"""`bakery lightmap`: a scene's light map with bounced light."""

from __future__ import annotations

import json

import click

from cli.common import command_line, run_with_bars
from cli.options import verbose_option
from cli.progress import StageBars


def _rgb(ctx, param, value):
    if value is None:
        return None
    try:
        vals = [float(x) for x in value.split(",")]
    except ValueError:
        raise click.BadParameter(f"expected R,G,B (or one number), got {value!r}") from None
    if len(vals) == 1:
        vals *= 3
    if len(vals) != 3:
        raise click.BadParameter(f"expected R,G,B (or one number), got {value!r}")
    return tuple(vals)


@click.command(short_help="Bake a scene's light map (bounced light, emitters, sky).")
@verbose_option
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "outdir", required=True, type=click.Path(file_okay=False),
              help="Output folder: lightmap.exr, scene.glb, report.json.")
@click.option("--res", type=click.IntRange(1, 16384), help="The map's size in texels (square). Default 512, or the "
              "atlas's own size with --texels-per-unit.")
@click.option("--texels-per-unit", type=click.FloatRange(min=0, min_open=True),
              help="Texel density of the atlas bakery makes (texels per scene unit), instead of packing into --res.")
@click.option("--samples", type=click.IntRange(1, 1 << 20), default=1024, show_default=True,
              help="Paths per texel, spread over its footprint.")
@click.option("--bounces", type=click.IntRange(0, 64), default=3, show_default=True,
              help="Bounces traced in full; then Russian roulette (unbiased) unless --no-roulette.")
@click.option("--no-roulette", is_flag=True, help="Stop paths after --bounces (biased: light beyond is lost).")
@click.option("--gather", is_flag=True, help="Final gathering: a first pass at a quarter of the samples, then each "
              "sample's first bounce reads that map where it lands instead of tracing on (faster for the same noise; "
              "bounced light blurred at the texel scale).")
@click.option("--sky", callback=_rgb, help="A uniform sky of linear radiance R,G,B (or one number).")
@click.option("--env", type=click.Path(file_okay=False), help="A sky from a cube map: a folder with px nx py ny pz nz "
              "images (bakery envmap writes them): float images (EXR, HDR) are linear radiance, 8- and 16-bit ones sRGB.")
@click.option("--denoise", is_flag=True, help="Intel Open Image Denoise, chart by chart (pip install 'bakery[denoise]').")
@click.option("--seed", type=int, default=0, show_default=True, help="Random-number seed (a bake is deterministic).")
@click.option("--padding", type=click.IntRange(0, 64), default=4, show_default=True,
              help="Texels of edge padding around the charts.")
@click.option("--allow-overlap", is_flag=True, help="Bake a TEXCOORD_1 whose charts overlap.")
@click.option("--overwrite", is_flag=True, help="Replace an earlier light map in the folder.")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON on stdout.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bars, no summary.")
def lightmap(scene, outdir, res, texels_per_unit, samples, bounces, no_roulette, gather, sky, env, denoise, seed,
             padding, allow_overlap, overwrite, as_json, quiet):
    """Bake the light map of SCENE (glTF / GLB, or OBJ with MTL): irradiance at every texel of
    one atlas of the whole scene, by path tracing: direct light from the KHR_lights_punctual
    lights, the emissive materials and the sky, and the light bounced between the surfaces
    (their base colour is their albedo).

    The light-map UVs are the scene's TEXCOORD_1 when every mesh has one (give --res), else one
    xatlas atlas of the whole scene. Writes lightmap.exr (float RGB irradiance), scene.glb (the
    scene with TEXCOORD_1 and the map named in its materials) and report.json into OUTDIR: all
    of them, or nothing."""
    from bakery.config import LightmapOptions
    from bakery.errors import OptionError
    from bakery.lightmap.files import lightmap_files

    try:
        options = LightmapOptions(res=res if res is not None or texels_per_unit else 512,
                                  texels_per_unit=texels_per_unit or 0.0, samples=samples, bounces=bounces,
                                  roulette=not no_roulette, sky=sky, env=env, denoise=denoise, seed=seed,
                                  padding=padding, allow_overlap=allow_overlap, gather=gather)
    except OptionError as exc:
        raise click.UsageError(str(exc)) from None
    if denoise:
        from bakery.lightmap.denoise import available

        if not available():
            click.echo("bakery: error: --denoise needs Intel Open Image Denoise: pip install 'bakery[denoise]'",
                       err=True)
            raise SystemExit(1)
    bars = StageBars(enabled=not quiet)
    report = run_with_bars(bars, lambda: lightmap_files(scene, outdir, options, overwrite=overwrite, progress=bars,
                                                        command=command_line()))
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        c, t = report["counts"], report["timings"]
        total = sum(t.values())
        rate = report["rays_per_second"]
        click.echo(f"light map {report['settings']['res']}x{report['settings']['res']} of {c['texels']:,} texels, "
                   f"{options.samples} paths each, {options.bounces} bounces"
                   f"{' + roulette' if options.roulette else ''}: {c['rays']:,} rays in {total:.2f} s "
                   f"({rate / 1e6:.2f} M rays/s) -> {outdir}", err=True)
        click.echo(f"  noise: {100 * report['noise']['relative_std_error_mean']:.2f} % (mean relative standard "
                   f"error of a texel)", err=True)
        for w in report["warnings"]:
            click.echo(f"  warning: {w}", err=True)
