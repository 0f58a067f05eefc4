"""`bakery preview`: a mesh rendered with its maps by bakery's own software rasterizer."""

from __future__ import annotations

import os

import click
import numpy as np

from cli.common import compile_note, fail, point_lights, triple
from cli.options import verbose, verbose_option
from cli.progress import StageBars


@click.command(short_help='Render a mesh with its maps (software rasterizer).')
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
@click.option("--lightmap", "scene_light_map", type=click.Path(dir_okay=False),
              help="A scene's light map (bakery lightmap's lightmap.exr, MESH its scene.glb), read through "
                   "TEXCOORD_1: base colour x irradiance / pi + emission.")
@click.option("--exposure", type=float, help="With --lightmap: stops applied to the radiance (default: the 90th "
              "percentile of the lit pixels at 0.8).")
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
def preview(mesh, out, normal_map, bump_map, bump_scale, color_map, ao_map, light_map, scene_light_map, exposure, high, size, supersample, filt,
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
    light_list = point_lights(lights)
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
    if exposure is not None and scene_light_map is None:
        raise click.UsageError("--exposure goes with --lightmap")
    if scene_light_map is not None:
        others = {"--normal": normal_map, "--bump": bump_map, "--color": color_map, "--ao": ao_map,
                  "--light-map": light_map, "--compare": compare or None, "--aov": aov, "--displace": displace_map,
                  "--turntable": turntable or None, "--env": env}
        given = [k for k, v in others.items() if v is not None]
        if given:
            raise click.UsageError(f"--lightmap renders the scene with its light map alone; {given[0]} does not go "
                                   "with it")

        def run_lightmapped():
            from bakery.preview.files import lightmap_preview_files

            cam = dict(eye=triple(eye), target=triple(target), up=triple(up), fov=fov, view=view_t)
            return lightmap_preview_files(mesh, scene_light_map, out, width=w, height=h, supersample=supersample,
                                          exposure=exposure, camera_args=cam, overwrite=overwrite, filter=filt)

        summary = _run(run_lightmapped)
        if not quiet:
            click.echo(f"wrote {summary['outputs'][0]} (exposure {summary['exposure_stops']:+.2f} stops)", err=True)
        return

    def run():
        env_faces = None
        if env == "sky":
            env_faces = "sky"
        elif env:
            from bakery.preview.envmap import read_cube

            env_faces = read_cube(env)
        opts = RenderOptions(width=w, height=h, supersample=supersample, filter=filt, cull_backfaces=cull, lit=not unlit,
                             env=env_faces, lights=tuple(light_list) or None,
                             material=Material(reflect=reflect if env else 0.0))
        maps = load_maps(normal_map, bump_map, color_map, convention=Convention(convention), bump_scale=bump_scale,
                         ao=ao_map, light=light_map)
        cam = dict(eye=triple(eye), target=triple(target), up=triple(up), fov=fov, view=view_t)
        return preview_files(mesh, out, maps=maps, high_path=high, options=opts, camera_args=cam, aov=aov,
                             compare=compare, turntable=turntable, overwrite=overwrite, displace=displace_map,
                             tessellate=tess, displace_scale=displace_scale)

    compile_note(StageBars(enabled=not quiet))
    summary = _run(run)
    if not quiet:
        if "stats" in summary:
            s, f = summary["stats"]["angle_deg"], summary["stats"]["flat"]["angle_deg"]
            first = " (the first view)" if len(summary.get("sheets", [])) > 1 else ""
            click.echo(f"normal angle to the high{first}: mean {s['mean']:.3f} median {s['median']:.3f} p95 {s['p95']:.3f} "
                       f"p99 {s['p99']:.3f} max {s['max']:.2f} deg over {summary['stats']['pixels']} pixels "
                       f"(flat map: mean {f['mean']:.3f}, p99 {f['p99']:.3f})", err=True)
        click.echo("wrote " + ", ".join(summary["outputs"]), err=True)


def _run(fn):
    """fn(): a bad option is a usage error, any other failure one line and exit 1."""
    from bakery.errors import OptionError

    try:
        return fn()
    except OptionError as exc:
        raise click.UsageError(str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - every failure becomes one line
        fail(exc, verbose())
