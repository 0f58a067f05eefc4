"""`bakery bench`: the speed/accuracy trade of every knob, measured."""

from __future__ import annotations

import os

import click

from cli.common import simple_run
from cli.options import verbose_option


@click.command(short_help='Measure every speed/accuracy knob; print the table.')
@verbose_option
@click.option("-o", "--output", "outdir", default="bakery-bench", show_default=True, type=click.Path(file_okay=False),
              help="Folder for trade.csv and trade.png.")
@click.option("--quick", is_flag=True, help="A small grid (under a minute): what the tests run.")
@click.option("--quiet", "-q", is_flag=True, help="No progress lines or table.")
def bench(outdir, quick, quiet):
    """Measure the speed/accuracy trade of every knob that trades (resolution, --supersample,
    --mip-mode, --ray-normals, --ao-rays, --ratio, --order) on scenes with known answers: prints
    a table, writes trade.csv and (with matplotlib: pip install 'bakery[plot]') trade.png."""
    from bakery.scenes import bench as bench_mod

    echo = (lambda *_: None) if quiet else (lambda line: click.echo(line, err=True))
    rows = simple_run(lambda: bench_mod.run(outdir, quick=quick, echo=echo))
    if not quiet:
        click.echo(bench_mod.table(rows))
        png = os.path.join(outdir, "trade.png")
        click.echo(f"wrote {os.path.join(outdir, 'trade.csv')}" + (f" and {png}" if os.path.exists(png) else
                   " (no trade.png: pip install 'bakery[plot]' for the plot)"), err=True)
