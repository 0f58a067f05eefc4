"""`bakery height2normal`: a normal map from a height image by finite differences."""

from __future__ import annotations

import click

from cli.common import simple_run
from cli.options import verbose_option


@click.command(short_help='Make a normal map from a height image.')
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
    from bakery.io.mipfiles import height_file_to_normal

    simple_run(lambda: height_file_to_normal(height_path, out, kernel=kernel, strength=strength,
                                              world_size=world_size, wrap=wrap, convention=convention,
                                              overwrite=overwrite))
