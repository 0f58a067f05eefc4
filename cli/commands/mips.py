"""`bakery mips`: a map's mip chain, averaged by its kind."""

from __future__ import annotations

import click

from cli.common import simple_run
from cli.options import verbose_option


@click.command(short_help="Write a map's mip chain, averaged by its kind.")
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
    from bakery.io.mipfiles import write_mips

    written = simple_run(lambda: write_mips(map_path, kind, outdir, container=container, normal_variance=normal_variance,
                                             convention=Convention(convention), padding=padding, overwrite=overwrite))
    if not quiet:
        click.echo(f"wrote {len(written)} file(s) to {outdir}", err=True)
