"""The `bakery` command group: one module per command in cli/commands/, registered here."""

from __future__ import annotations

import logging

import click

from cli.options import set_verbose


def _keep_freed_memory() -> None:
    """Ask glibc to keep freed memory for reuse rather than hand it back to the kernel.

    A bake allocates and frees the same tile-sized arrays over and over; by default glibc
    serves arrays over its (adaptive) mmap threshold with fresh pages and trims freed ones, so
    every tile pays page faults again (measured: 270k faults and 1.5 s of system time at 2048^2,
    50k and 0.25 s with this). Peak memory stays what the largest tile needs. Not glibc: no-op.
    """
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return
    M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD = -1, -2, -3
    mallopt(M_MMAP_THRESHOLD, 32 << 20)  # glibc's largest allowed value
    mallopt(M_TRIM_THRESHOLD, 1 << 30)
    mallopt(M_TOP_PAD, 64 << 20)


class _Group(click.Group):
    """The command group; it keeps the words of the command line for the report."""

    def parse_args(self, ctx, args):
        ctx.meta["bakery.argv"] = ["bakery", *args]
        return super().parse_args(ctx, args)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--verbose", is_flag=True, help="Show tracebacks and debug logging.")
@click.version_option(package_name="bakery")
def cli(verbose: bool) -> None:
    """bakery bakes texture maps (tangent-space normals, height, AO, light and the rest) from a
    high mesh onto a low-poly by ray casting, and previews them.

    Start with `bakery demo`: it bakes the built-in sample into bakery-demo/. Then
    `bakery bake HIGH --low LOW -o OUTDIR`; `bakery COMMAND --help` for each command."""
    set_verbose(verbose)
    _keep_freed_memory()
    logging.basicConfig(level=logging.DEBUG if verbose else logging.WARNING, format="%(name)s: %(message)s")
    # Python's warnings (numpy's floating-point ones among them) are for developers: logged, shown
    # with --verbose only; what a user must know is in the one-line errors and the report
    logging.captureWarnings(True)
    logging.getLogger("py.warnings").setLevel(logging.DEBUG if verbose else logging.CRITICAL)


def _register() -> None:
    from cli.commands import bake, batch, bench, config, demo, envmap, height2normal, lightmap, mips, preview, report  # noqa: F401

    for module, name in ((bake, "bake"), (batch, "batch"), (bench, "bench"), (config, "config_command"),
                         (demo, "demo"), (envmap, "envmap"), (height2normal, "height2normal"), (lightmap, "lightmap"), (mips, "mips"), (report, "report"),
                         (preview, "preview")):
        command = getattr(module, name)
        cli.add_command(command, "config" if name == "config_command" else None)


_register()
