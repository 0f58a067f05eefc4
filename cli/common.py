"""What the commands share: one-line failures, the command line for the report, the first
preview's note, the light and triple parsers."""

from __future__ import annotations

import sys
import traceback

import click

from cli.options import verbose


def fail(exc: BaseException, verbose: bool) -> None:
    """One line on stderr and exit 1 (traceback only with --verbose). A failure that follows an
    interruption (a library that swallowed it, then tripped over what it left half done) is the
    interruption."""
    from bakery import interrupts
    from bakery.errors import BakeryError

    if interrupts.received() is not None:
        raise interrupts.Interrupted(interrupts.received()) from exc

    if verbose:
        traceback.print_exception(exc, file=sys.stderr)
    if isinstance(exc, BakeryError):
        click.echo(f"bakery: error: {exc}", err=True)
    elif isinstance(exc, MemoryError):
        click.echo("bakery: error: out of memory (try a smaller --res or --supersample)", err=True)
    elif isinstance(exc, OSError):
        click.echo(f"bakery: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), err=True)
    else:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        click.echo(f"bakery: internal error: {type(exc).__name__}: {first} (run with --verbose for details)", err=True)
    sys.exit(1)


def compile_note(bars) -> None:
    """On a terminal, say that the first preview compiles the rasterizer's loops (numba caches
    them on disk for every later run), before the wait."""
    if not bars.enabled:
        return
    from bakery.preview import jit

    if jit.cached() is False:
        click.echo("bakery: the first preview compiles its inner loops once (about 25 s); later runs start at "
                   "once", err=True)


def command_line() -> list[str] | None:
    """The words of this run's command line (for the report), when run through the group."""
    ctx = click.get_current_context(silent=True)
    return ctx.find_root().meta.get("bakery.argv") if ctx is not None else None


def run_with_bars(bars, fn):
    """fn() under the stage bars; the bars closed whatever happens, a failure one line and exit 1."""
    try:
        return fn()
    except click.exceptions.Exit:
        raise
    except Exception as exc:  # noqa: BLE001 - every failure becomes one line
        bars.close()
        fail(exc, verbose())
    finally:
        bars.close()


def simple_run(fn):
    """Run a library call and map failures to one line and exit 1."""
    try:
        return fn()
    except click.exceptions.Exit:
        raise
    except (Exception,) as exc:  # noqa: B014
        fail(exc, verbose())


def point_lights(specs) -> list:
    """--light X,Y,Z[,INTENSITY] options of the preview commands as shade.Light."""
    from bakery.preview.shade import Light

    out = []
    for spec in specs:
        try:
            vals = [float(x) for x in spec.split(",")]
            assert len(vals) in (3, 4)
        except (ValueError, AssertionError):
            raise click.UsageError(f"--light is X,Y,Z[,INTENSITY], got {spec!r}") from None
        out.append(Light(tuple(vals[:3]), vals[3] if len(vals) == 4 else 1.0))
    return out


def triple(text):
    if text is None:
        return None
    try:
        vals = [float(x) for x in str(text).split(",")]
    except ValueError:
        raise click.BadParameter(f"expected X,Y,Z, got {text!r}") from None
    if len(vals) != 3:
        raise click.BadParameter(f"expected X,Y,Z, got {text!r}")
    return tuple(vals)
