"""`bakery config --print`: the resolved settings of a bake command line as TOML."""

from __future__ import annotations

import click

from cli.commands.bake import bake_options_from, resolve
from cli.options import SectionedCommand, bake_options, low_options


@click.command("config", cls=SectionedCommand, short_help='Print the resolved settings of a bake as TOML.')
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
    from cli.settings import dump

    if not do_print:
        raise click.UsageError("say what to do: bakery config --print [OPTIONS] writes the resolved settings")
    low_kw = dict(faces=faces, ratio=ratio, order=order, uv_method=uv_method, texels_per_unit=texels_per_unit,
                  chart_padding=chart_padding, uv_timeout=uv_timeout)
    quality = kw["quality"]
    _, record = resolve(low, cage, low_kw, kw)
    if low is None:  # the generated low's resolved defaults
        low_kw["order"] = low_kw["order"] or "simplify-first"
        if low_kw["faces"] is None and low_kw["ratio"] is None:
            low_kw["ratio"] = 0.02
    try:
        from bakery.errors import OptionError

        bake_options_from(**{k: v for k, v in kw.items() if k not in ("overwrite", "quiet", "as_json", "quality",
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
