"""`bakery batch`: the assets of a manifest, each one task on Dask distributed."""

from __future__ import annotations

import os
import sys
import time

import click

from cli.commands.bake import bake
from cli.common import simple_run
from cli.options import verbose_option


@click.command(short_help='Bake the assets of a manifest, skipping up-to-date ones.')
@verbose_option
@click.argument("manifest", type=click.Path(dir_okay=False, exists=True))
@click.option("-j", "--jobs", type=click.IntRange(1, 256), default=os.cpu_count() or 1, show_default=True,
              help="Worker processes of the local cluster (each bake still uses its threads).")
@click.option("--scheduler", default=None,
              help="An existing Dask cluster's scheduler (tcp://HOST:PORT, from `dask scheduler`) instead of a "
                   "local one; its workers must see the same paths.")
@click.option("--keep-going/--stop-on-error", default=True, show_default=True,
              help="After an asset fails, bake the rest (default), or start no new asset.")
@click.option("--quiet", "-q", is_flag=True, help="No progress lines or summary.")
def batch(manifest, jobs, scheduler, keep_going, quiet):
    """Bake every asset of MANIFEST.toml, each one task on Dask distributed; skip the assets
    whose outputs are up to date. Writes MANIFEST.batch.json beside the manifest (each asset's
    status, time, warnings and error); exit 1 if any failed.

    Ctrl-C (or SIGTERM) stops the workers: the assets that finished are kept, those being baked
    are left unwritten, and the summary says which."""
    from bakery.batch import runner as batch_mod
    from bakery.interrupts import Interrupted
    from cli import manifest as manifest_mod

    try:
        assets = manifest_mod.load(manifest, bake)
    except click.BadParameter as exc:
        raise click.UsageError(exc.format_message()) from None
    echo = (lambda line: None) if quiet or not sys.stderr.isatty() else (lambda line: click.echo(line, err=True))
    bad = {a.name: manifest_mod.check(a, bake) for a in assets}
    runnable = [a for a in assets if bad[a.name] is None]
    t0 = time.perf_counter()
    stopped = None
    try:
        results = simple_run(lambda: batch_mod.run(runnable, jobs=jobs, scheduler=scheduler, keep_going=keep_going,
                                                    echo=echo))
    except Interrupted as exc:
        stopped, results = exc, getattr(exc, "results", None) or []
    by_name = {r["name"]: r for r in results}
    for a in assets:
        if bad[a.name] is not None:
            by_name[a.name] = {"name": a.name, "status": "failed", "seconds": 0.0, "warnings": [],
                               "error": f"bad settings: {bad[a.name]}"}
    rows = [by_name.get(a.name) or {"name": a.name, "status": "not started", "seconds": 0.0, "warnings": [],
                                    "error": "the batch was interrupted"} for a in assets]
    for a, r in zip(assets, rows):  # where each asset's files are (the review page reads them)
        r["out"] = os.path.dirname(os.path.abspath(a.report))
    statuses = ("baked", "up to date", "failed", "interrupted", "not started")
    summary = {"manifest": os.path.abspath(manifest), "scheduler": scheduler or f"local, {jobs} workers",
               "seconds": round(time.perf_counter() - t0, 3),
               "counts": {s: sum(r["status"] == s for r in rows) for s in statuses}, "assets": rows}
    from bakery.interrupts import deferred
    from bakery.io.outputs import write_json

    path = batch_mod.summary_path(manifest)
    with deferred():
        write_json(path, summary)
    review = os.path.splitext(os.path.splitext(path)[0])[0] + ".review.html"
    try:  # the review page beside the summary: a page that cannot be made costs no bake
        from bakery.review import write_review

        write_review([path], review, title=f"bakery batch: {os.path.basename(manifest)}")
    except Exception as exc:  # noqa: BLE001
        click.echo(f"bakery: warning: the review page could not be written: {exc}", err=True)
    c = summary["counts"]
    counts = ", ".join(f"{c[s]} {s}" for s in statuses if c[s] or s in ("baked", "up to date", "failed"))
    if stopped is not None:
        click.echo(f"bakery: interrupted: {counts}; the interrupted assets are unwritten; "
                   f"{os.path.basename(path)} beside the manifest", err=True)
        sys.exit(stopped.exit_code)
    if not quiet:
        click.echo("| asset | status | seconds | warnings | error |")
        click.echo("|---|---|---|---|---|")
        for r in rows:
            click.echo(f"| {r['name']} | {r['status']} | {r['seconds']:.1f} | {len(r['warnings'])} | {r['error'] or ''} |")
        for r in rows:
            for w in r["warnings"]:
                click.echo(f"{r['name']}: warning: {w}", err=True)
        click.echo(f"{counts} in {summary['seconds']:.1f} s; {os.path.basename(path)} and "
                   f"{os.path.basename(review)} beside the manifest", err=True)
    if c["failed"] or c["not started"] or c["interrupted"]:
        sys.exit(1)
