"""`bakery report`: the review page of bakes, batches and bench runs."""

from __future__ import annotations

import os

import click

from cli.common import simple_run
from cli.options import verbose_option


@click.command(short_help="Write a review page (HTML) of bakes, batches and bench runs.")
@verbose_option
@click.argument("paths", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", "out", default="report.html", show_default=True, type=click.Path(dir_okay=False),
              help="The page (.html); its images go into a folder beside it (NAME_files).")
@click.option("--title", help="The page's title.")
@click.option("--overwrite", is_flag=True, help="Replace an existing page.")
@click.option("--quiet", "-q", is_flag=True, help="No summary.")
def report(paths, out, title, overwrite, quiet):
    """Write a review page of PATHS: bake folders (report.json and the maps), batch summaries
    (NAME.batch.json, or the folder holding one), folders of bake folders, `bakery bench`
    folders. One static HTML file that works opened from the disk or from any server: every map
    as a thumbnail (click for full size), the compare sheet, misses, error figures, settings,
    times and warnings per asset, a sortable table of them all with failed assets first, a
    filter box, turntables. What is missing is named on the page; the command fails only when
    it cannot write the page."""
    from bakery.errors import OutputError
    from bakery.review import write_review

    if not out.lower().endswith((".html", ".htm")):
        raise click.UsageError(f"-o is the page's file name, ending in .html, got {out!r}")

    def run():
        if os.path.exists(out) and not overwrite:
            raise OutputError(f"{out} exists (use --overwrite to replace it)")
        return write_review(list(paths), out, title=title)

    got = simple_run(run)
    if not quiet:
        extra = f"; {got['missing']} files missing (named on the page)" if got["missing"] else ""
        for n in got["notes"]:
            click.echo(f"bakery: note: {n}", err=True)
        click.echo(f"wrote {out}: {got['assets']} assets{extra}", err=True)
