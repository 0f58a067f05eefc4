"""`bakery demo`: the built-in sample scene written, baked and previewed."""

from __future__ import annotations

import contextlib
import json
import os

import click

from cli.commands.bake import run_bake
from cli.common import fail
from cli.options import SectionedCommand, bake_options, verbose


@click.command(cls=SectionedCommand, short_help='Start here: bake and preview the built-in sample.')
@click.argument("outdir", type=click.Path(file_okay=False), default="bakery-demo", required=False)
@bake_options(demo=True)
def demo(outdir, **kw):
    """Start here: write the built-in sample scene (a noise-displaced sphere over its low-poly) to
    OUTDIR/scene (default bakery-demo), bake it, and render its compare sheet (preview.png).

    Running it again replaces the earlier demo in OUTDIR; anything else there is replaced only
    with --overwrite."""
    from bakery.errors import BakeryError
    from bakery.scenes.demo import remove_made, write_demo_scene

    if not kw["overwrite"] and _is_demo(os.path.join(outdir, f"{kw['name']}_report.json" if kw["name"] else
                                                   "report.json")):
        kw["overwrite"] = True  # an earlier demo's outputs, listed by its report
    made, fresh = [], not os.path.exists(outdir)
    try:
        try:
            high, low, made = write_demo_scene(os.path.join(outdir, "scene"), overwrite=kw["overwrite"])
        except (BakeryError, Exception) as exc:  # noqa: B014
            fail(exc, verbose())
        kw["preview"] = True  # the demo always shows its compare sheet
        cold = _first_run()
        run_bake(high, low, outdir, **kw)
    except BaseException:
        remove_made(made)  # a demo that did not finish leaves no scene of its own behind
        if fresh:
            with contextlib.suppress(OSError):
                os.rmdir(outdir)
        raise
    if cold:
        _warm_in_background()
    if not kw["quiet"] and not kw["as_json"]:
        click.echo(f"scene: {high} (high), {low} (low); maps, report.json and preview.png (high | low / "
                   f"low with its maps | normal-angle heat map) in {outdir}", err=True)
        if cold:
            click.echo("bakery: this first demo drew its preview with numpy; the preview's compiled loops are being "
                       "built in the background (about 30 s), for every later preview", err=True)


def _first_run() -> bool:
    """Whether the preview's compiled loops are not in numba's cache yet: then this demo draws its
    compare sheet with the numpy code they replace (the same pixels; seconds instead of the 25 s
    of compiling), and compiles them afterwards in the background."""
    from bakery.preview import jit

    if os.environ.get("BAKERY_NO_WARMUP") or not jit.enabled() or jit.cached() is not False:
        return False
    os.environ["BAKERY_NO_JIT"] = "1"
    return True


def _warm_in_background() -> None:
    """A detached process that runs the demo once more into a temporary folder with the compiled
    loops, so they are compiled and cached; it outlives this one and removes its folder."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "BAKERY_NO_JIT"}
    env["BAKERY_NO_WARMUP"] = "1"
    script = ("import shutil, subprocess, sys, tempfile\n"
              "d = tempfile.mkdtemp(prefix='bakery-warm-')\n"
              "try:\n"
              "    subprocess.run([sys.executable, '-m', 'cli', 'demo', d + '/demo', '-q'], "
              "stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)\n"
              "finally:\n"
              "    shutil.rmtree(d, ignore_errors=True)\n")
    try:
        subprocess.Popen([sys.executable, "-c", script], env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True, cwd=os.path.dirname(os.path.dirname(
                             os.path.dirname(os.path.abspath(__file__)))))
    except OSError:
        pass  # the next preview compiles them instead


def _is_demo(report_path: str) -> bool:
    """The report is an earlier `bakery demo`'s."""
    try:
        with open(report_path) as fh:
            command = json.load(fh).get("bakery", {}).get("command") or []
    except (OSError, ValueError, AttributeError):
        return False
    return next((w for w in command[1:] if not w.startswith("-")), None) == "demo"
