"""The `bakery` console script. Ctrl-C (SIGINT) and SIGTERM are taken over before anything heavy
is imported, so an interruption at any moment, the first tenth of a second included, ends the
run with one line and the shell's exit code (130 for Ctrl-C, 143 for SIGTERM) and writes
nothing (bakery.io.staging)."""

import os
import signal
import sys


def install_interrupts() -> None:
    """Both signals raise bakery.interrupts.Interrupted; a background job's ignored SIGINT stays
    ignored, except in a batch's bakes, which the batch's Ctrl-C must reach; a batch's bake ends
    with its worker."""
    from bakery import interrupts

    # (a batch's worker processes ignore SIGINT, and so would its bakes: bakery.batch.runner)
    interrupts.install(sigint=signal.getsignal(signal.SIGINT) is not signal.SIG_IGN
                       or bool(os.environ.get("BAKERY_BATCH_PARENT")))
    _die_with_parent()


def _die_with_parent() -> None:
    """A batch's bake (BAKERY_BATCH_PARENT set to its worker's pid) ends with SIGTERM when its
    worker process ends, however that ends (Linux's PR_SET_PDEATHSIG): a stopped batch leaves
    no bake running on to write its asset."""
    parent = os.environ.get("BAKERY_BATCH_PARENT")
    if not parent:
        return
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError, ValueError):
        return
    if str(os.getppid()) != parent:  # the worker ended before the line above
        os.kill(os.getpid(), signal.SIGTERM)


def interrupted(exc) -> int:
    """Say that the run was interrupted, in one line; the exit code."""
    sys.stderr.write("bakery: interrupted after its outputs were written\n" if exc.completed else
                     "bakery: interrupted; nothing written\n")
    sys.stderr.flush()
    return exc.exit_code


def main() -> None:
    """The `bakery` command. A run that ends with only the main thread left ends the process
    at once, with its streams flushed: every output is already in place (staged and moved), and
    the interpreter's teardown would only unload the compiled loops, about 0.16 s of a
    preview's two seconds."""
    from bakery import interrupts

    install_interrupts()
    try:
        from cli.main import cli

        cli(prog_name="bakery")
        code = 0
    except SystemExit as exc:
        if exc.code is not None and not isinstance(exc.code, int):
            raise
        code = exc.code or 0
    except interrupts.Interrupted as exc:
        code = interrupted(exc)
    import threading

    if threading.active_count() > 1:  # somebody else's threads (a Dask client): a normal exit
        sys.exit(code)
    import logging

    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


if __name__ == "__main__":
    main()
