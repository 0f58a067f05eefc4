"""`bakery envmap`: a scene's six cube-map faces, for reflections."""

from __future__ import annotations

import os

import click

from cli.common import point_lights, simple_run, triple
from cli.options import verbose_option


@click.command(short_help="Render a scene's six cube-map faces for reflections.")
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
    from bakery.io.imageio import write_image
    from bakery.mesh import load_mesh
    from bakery.preview.envmap import FACE_NAMES
    from bakery.preview.envmap import envmap as make_envmap

    at_t = triple(at) if at else None
    light_list = point_lights(lights)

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

    paths, info = simple_run(run)
    if not quiet:
        click.echo(f"wrote {len(paths)} faces of {size}x{size} seen from {tuple(round(x, 4) for x in info['at'])} "
                   f"to {outdir}", err=True)
