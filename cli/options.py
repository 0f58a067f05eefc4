"""The options the commands share, in one place, and the help that lists them by section.

`bake`, `demo` and `config` take the bake options; `bake` and `config` the options of a
generated low. `--help` lists them in sections (inputs and outputs, maps, rays, quality,
making the low), in the order a user meets them.
"""

from __future__ import annotations

import logging

import click

# help sections: (title, parameter names), in the order --help lists them
SECTIONS = (
    ("Inputs and outputs", ("low", "cage", "outdir", "uv_set", "config", "name", "preview", "overwrite", "quiet", "as_json",
                            "verbose", "help")),
    ("Maps", ("res", "maps", "fmt", "names", "udim", "convention", "padding", "mips", "mip_mode", "mip_container",
              "normal_variance", "ao_rays", "thickness_rays", "ao_distance", "ao_include_low", "curvature_scale", "id_source",
              "high_normal_maps", "lights", "light_dirs", "bounces", "color_source", "color_frequency", "color_amplitude",
              "color_phase", "seed")),
    ("Rays", ("front", "rear", "ray_normals", "match", "write_cage", "strict", "high_normals",
              "high_smooth_angle")),
    ("Quality", ("quality", "supersample")),
    ("Making the low (only without --low)", ("faces", "ratio", "order", "uv_method", "texels_per_unit",
                                             "chart_padding", "uv_timeout")),
)


class SectionedCommand(click.Command):
    """A command whose --help lists its options in SECTIONS (the rest under "Options")."""

    def format_options(self, ctx, formatter):
        rows = {}
        for param in self.get_params(ctx):
            rec = param.get_help_record(ctx) if isinstance(param, click.Option) else None
            if rec is not None:
                rows["help" if "--help" in param.opts else param.name] = rec
        for title, names in SECTIONS:
            got = [rows.pop(n) for n in names if n in rows]
            if got:
                with formatter.section(title):
                    formatter.write_dl(got)
        if rows:
            with formatter.section("Options"):
                formatter.write_dl(list(rows.values()))


class _Verbose:
    on = False


def _set_verbose(ctx, param, value):
    if value:
        _Verbose.on = True
        logging.getLogger().setLevel(logging.DEBUG)


def verbose_option(f):
    """--verbose, taken after the command as before it (`bakery bake ... --verbose`)."""
    return click.option("--verbose", is_flag=True, expose_value=False, is_eager=True, callback=_set_verbose,
                        help="Show tracebacks and debug logging.")(f)


def verbose() -> bool:
    return _Verbose.on


def set_verbose(on: bool) -> None:
    """The group's --verbose (each run starts from it; a command's own --verbose adds to it)."""
    _Verbose.on = on


def _load_config(ctx, param, value):
    """--config: the file's settings become the command's defaults (flags given override them)."""
    if value is not None:
        from .settings import load

        ctx.default_map = load(value, ctx.command, base=ctx.default_map)
    return value


def _apply(f, decorators):
    for d in reversed(decorators):
        f = d(f)
    return f


def bake_options(f=None, *, demo: bool = False):
    """The options `bake`, `demo` and `config` share (the demo always previews: no --preview)."""
    if f is None:
        return lambda g: bake_options(g, demo=demo)
    decorators = [
        click.option("--config", type=click.Path(dir_okay=False), is_eager=True, expose_value=True,
                     callback=_load_config,
                     help="A settings file (TOML): [bake] and [low] tables keyed by the long flag names; flags "
                          "given override it. `bakery config --print` writes one."),
        click.option("--name", default="", help="Start every output file's name with NAME_ (crate_normal.png, "
                                                "crate_low.glb, crate_report.json)."),
        click.option("--res", default="1024", show_default=True, help="Map size: N or WxH texels (1..16384)."),
        click.option("--maps", default="normal,height", show_default=True,
                     help="Comma-separated maps: normal, height, bump, object_normal, ao (ambient occlusion), "
                          "bent_normal, thickness, curvature, position, id, opacity, light (light.exr, with "
                          "--light/--light-dir); the high's material: color, roughness, metallic, emissive; and the "
                          "diagnostics misses (misses.png: no hit red, back-face hits blue, overlapping UVs yellow) "
                          "and distance (distance.exr)."),
        click.option("--curvature-scale", type=float, default=None,
                     help="curvature.png: the mean curvature |H| (1/mesh units) shown white (convex) or black "
                          "(concave). [default: the 99th percentile of the bake's |H|]"),
        click.option("--id-source", type=click.Choice(["auto", "material", "part", "vertex"]), default="auto",
                     show_default=True,
                     help="id: colour the high's materials (glTF, OBJ usemtl), parts (OBJ objects, glTF nodes) or "
                          "vertex colours; auto: the first of them it has."),
        click.option("--high-normal-maps/--no-high-normal-maps", default=True, show_default=True,
                     help="normal, object_normal: the high's own normal textures perturb its normal (a mid-poly "
                          "high's detail baked in)."),
        click.option("--udim", type=click.Choice(["auto", "on", "off"]), default="auto", show_default=True,
                     help="UDIM tiles (MAP.1001.png ...): auto when the low's UVs leave 0..1; off refuses such a low."),
        click.option("--uv-set", "uv_set", default=None,
                     help="The low's UV set to bake into: its index (FBX: in the file's order; glTF: 0 TEXCOORD_0, 1 "
                          "TEXCOORD_1) or an FBX UV set's name. [default: the first]"),
        click.option("--names", type=click.Choice(["bakery", "painter"]), default="bakery", show_default=True,
                     help="File names: bakery's (normal.png), or Substance 3D Painter's mesh-map names "
                          "(TEXTURESET_normal_base.png; the texture set is --name, else DefaultMaterial)."),
        click.option("--front", default=None,
                     help="How far outside the low surface rays search (a distance). [default: measured: 1.5x the "
                          "largest low-to-high distance along the rays]"),
        click.option("--rear", default=None,
                     help="How far inside the low surface rays search (a distance). [default: measured]"),
        click.option("--high-normals", type=click.Choice(["file", "angle"]), default="file", show_default=True,
                     help="The high's shading normals: the file's as stored (smoothed by angle when it has none), or "
                          "smoothed by angle whatever it stores."),
        click.option("--high-smooth-angle", type=click.FloatRange(0, 180), default=40.0, show_default=True,
                     help="Degrees: smoothing by angle splits the high's normals at edges whose faces meet at more "
                          "than this (180: smooth everywhere)."),
        click.option("--ray-normals", type=click.Choice(["smooth", "low"]), default="smooth", show_default=True,
                     help="Cast rays along the low's normals averaged at each position (smooth: the rays of both "
                          "sides of a hard edge meet) or along its own split normals (low). Maps are encoded in the "
                          "low's own frames either way."),
        click.option("--match", type=click.Choice(["auto", "name", "off"]), default="auto", show_default=True,
                     help="Bake each low part (OBJ object or group, glTF node) only against its high parts: X, X_low "
                          "or X_lo against X, X_high, X_hi, X_high*. auto: by name when both meshes have more than "
                          "one named part."),
        click.option("--ao-rays", type=click.IntRange(1, 65536), default=64, show_default=True,
                     help="ao and bent_normal: rays per texel (cosine-weighted, low-discrepancy, seeded per texel; "
                          "spread over the texel's supersamples)."),
        click.option("--thickness-rays", type=click.IntRange(1, 65536), default=None,
                     help="thickness: rays per texel. [default: an eighth of --ao-rays, at least 4: thickness is as "
                          "accurate with an eighth of the rays AO needs]"),
        click.option("--ao-distance", default=None,
                     help="ao: how far occluders count; thickness: its normalizing distance (a distance). "
                          "[default: 10%]"),
        click.option("--ao-include-low", is_flag=True, help="ao and light: the low occludes too."),
        click.option("--light", "lights", multiple=True,
                     help="light: a point light X,Y,Z[,INTENSITY] (mesh units; repeatable)."),
        click.option("--light-dir", "light_dirs", multiple=True,
                     help="light: a directional light X,Y,Z[,INTENSITY], towards the light (repeatable)."),
        click.option("--bounces", type=click.IntRange(0, 64), default=0, show_default=True,
                     help="light: bounces between the high's surfaces (path tracing, --ao-rays paths per texel, "
                          "albedo the high's base colour); 0: direct light only."),
        click.option("--write-cage", is_flag=True,
                     help="Also write cage.obj: the cage the bake used (--cage, or the low pushed out by --front "
                          "along the ray directions), to edit and bake with again."),
        click.option("--quality", type=click.Choice(["draft", "balanced", "production"]), default=None,
                     help="A preset of the knobs that trade speed for accuracy (--supersample, --ao-rays, "
                          "--mip-mode, --ray-normals, and --ratio/--order for a generated low), chosen from "
                          "`bakery bench`'s measured curves; flags given override it. [default: none]"),
        click.option("--strict", is_flag=True,
                     help="Exit 1 when most texels of a chart find no surface (else a warning naming the distances "
                          "that reach the high)."),
        click.option("--supersample", type=click.IntRange(1, 16), default=1, show_default=True,
                     help="K: K x K samples per texel, averaged as vectors."),
        click.option("--padding", type=click.IntRange(0, 4096), default=16, show_default=True,
                     help="Texels of edge padding around charts."),
        click.option("--format", "fmt", type=click.Choice(["png16", "png8", "exr"]), default="png16", show_default=True,
                     help="File of the normal, object_normal, ao and thickness maps: 16-bit PNG, dithered 8-bit PNG, "
                          "or half-float EXR. (height, light and distance are float EXR, color and misses 8-bit "
                          "PNG, bump 16-bit PNG, whatever this says.)"),
        click.option("--convention", type=click.Choice(["gl", "dx"]), default="gl", show_default=True,
                     help="Normal map green: up (OpenGL, Blender, glTF, Unity) or down (DirectX, Unreal)."),
        click.option("--color-source", type=click.Choice(["auto", "texture", "vertex", "perlin", "turbulence", "marble",
                                                          "wood"]), default="auto", show_default=True,
                     help="color: the high's texture or vertex colours (auto), or a solid texture."),
        click.option("--color-frequency", type=float, default=4.0, show_default=True,
                     help="color: solid texture frequency, cycles per mesh unit."),
        click.option("--color-amplitude", type=float, default=2.0, show_default=True,
                     help="color: solid texture noise amplitude (marble veins, wood ring wobble)."),
        click.option("--color-phase", type=float, default=0.0, show_default=True,
                     help="color: solid texture phase, radians."),
        click.option("--seed", type=int, default=0, show_default=True,
                     help="Noise seed of the solid textures and of the ao/thickness ray patterns."),
        click.option("--mips", is_flag=True, help="Write every map's mip chain down to 1x1."),
        click.option("--mip-mode", type=click.Choice(["filter", "rebake"]), default="filter", show_default=True,
                     help="With --mips: filter each level from the one above, or ray-cast it anew."),
        click.option("--container", "mip_container", type=click.Choice(["files", "exr"]), default="files",
                     show_default=True, help="With --mips: one file per level, or one mipmapped EXR per map."),
        click.option("--normal-variance", is_flag=True,
                     help="With --mips: keep each normal level's lost length |mean n| (Toksvig) in the alpha "
                          "channel."),
    ]
    if not demo:
        decorators.append(click.option("--preview", is_flag=True,
                                       help="Also render preview.png: high, low, low with maps, heat map."))
    decorators += [
        click.option("--overwrite", is_flag=True,
                     help="Replace an earlier bake in the output folder (the files its report lists)."),
        click.option("--quiet", "-q", is_flag=True, help="No progress bars or summary."),
        click.option("--json", "as_json", is_flag=True, help="Print the report as JSON on stdout."),
        verbose_option,
    ]
    return _apply(f, decorators)


def low_options(f):
    """The options of a generated low (`bake` and `config`)."""
    return _apply(f, [
        click.option("--faces", type=click.IntRange(4, None), help="Triangles of the generated low."),
        click.option("--ratio", type=click.FloatRange(0, 1, min_open=True),
                     help="Triangles of the generated low as a fraction of HIGH's. [default: 0.02]"),
        click.option("--order", type=click.Choice(["simplify-first", "uv-first"]), default=None,
                     help="simplify-first (fast): decimate, then unwrap the low; uv-first: unwrap HIGH, then "
                          "UV-preserving decimation. [default: simplify-first]"),
        click.option("--uv", "uv_method", type=click.Choice(["xatlas", "planar", "cylindrical", "spherical", "box"]),
                     default="xatlas", show_default=True, help="How a low without UVs gets them (a --low too)."),
        click.option("--texels-per-unit", type=click.FloatRange(0, None), default=0.0, show_default=True,
                     help="xatlas texel density, texels per mesh unit (0: chosen from --res)."),
        click.option("--chart-padding", type=click.IntRange(0, 256), default=4, show_default=True,
                     help="Texels between charts in the atlas."),
        click.option("--uv-timeout", type=click.FloatRange(1, None), default=600.0, show_default=True,
                     help="Seconds xatlas may run before the box-projection fallback is used."),
    ])
