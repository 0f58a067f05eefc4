"""A run's outputs staged and moved into place together: every file is written into a hidden
folder inside the output folder (``.bakery-staging-PID``, on the same file system, so a rename
is atomic), and only when all of them are there are they renamed into place, inside a section
no interrupt cuts (interrupts.deferred). A run that fails or is interrupted before that leaves
the output folder as it was: the staging folder is removed, and so is an output folder the run
created.

The report is the record of a bake: it is removed first and renamed into place last, so a
folder holding a report holds exactly the files it lists. A run that replaces an earlier bake
(--overwrite) removes the files that bake's report lists and this one does not write; a file
no report lists (one bakery did not write) is never touched.
"""

from __future__ import annotations

import json
import os
import shutil

from bakery.interrupts import check, deferred

PREFIX = ".bakery-staging-"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _sweep(folder: str) -> None:
    """Remove staging folders left by processes that no longer run (killed with SIGKILL)."""
    try:
        names = os.listdir(folder)
    except OSError:
        return
    for name in names:
        if name.startswith(PREFIX) and name[len(PREFIX):].isdigit() and not _alive(int(name[len(PREFIX):])):
            shutil.rmtree(os.path.join(folder, name), ignore_errors=True)


def previous_outputs(report_path: str) -> list[str]:
    """The files (paths) the report at report_path lists as its bake's outputs; [] without one."""
    try:
        with open(report_path) as fh:
            listed = json.load(fh).get("outputs", {})
    except (OSError, ValueError, AttributeError):
        return []
    folder = os.path.dirname(report_path)
    names = listed.values() if isinstance(listed, dict) else []
    # plain names in the report's own folder only: a report cannot send a removal elsewhere
    return [os.path.join(folder, n) for n in names
            if isinstance(n, str) and n and os.path.basename(n) == n and n not in (".", "..")]


class Staging:
    """The staging folder of one run's outputs in `outdir` (created, with outdir, on entry).

    Use as a context manager: on an exception (Interrupted included) before :meth:`commit`,
    everything this run made is removed.
    """

    def __init__(self, outdir: str):
        self.outdir = outdir
        self.dir = os.path.join(outdir, f"{PREFIX}{os.getpid()}")
        self.created: list[str] = []  # folders this run made, innermost first
        self.committed = False

    def __enter__(self) -> "Staging":
        missing = []
        d = os.path.abspath(self.outdir)
        while not os.path.exists(d):
            missing.append(d)
            d = os.path.dirname(d)
        os.makedirs(self.outdir, exist_ok=True)
        self.created = missing
        _sweep(self.outdir)
        if os.path.exists(self.dir):
            shutil.rmtree(self.dir)
        os.mkdir(self.dir)
        return self

    def path(self, final: str) -> str:
        """Where the file that ends at `final` (in the output folder) is written first."""
        return os.path.join(self.dir, os.path.basename(final))

    def commit(self, finals: list[str], report: str | None = None, replace: list[str] = ()) -> None:
        """Move the staged files of `finals` into place, `report` (one of them) last; before
        that, remove the previous report and the files of `replace` (the previous bake's
        outputs) that this run does not write."""
        keep = {os.path.abspath(p) for p in finals}
        check()  # an interruption whose exception a library swallowed still stops the run here
        with deferred():
            if report is not None and os.path.exists(report):
                os.unlink(report)
            for old in replace:
                if os.path.abspath(old) not in keep and os.path.isfile(old):
                    os.unlink(old)
                elif os.path.abspath(old) not in keep and os.path.isdir(old) and old.endswith("_files"):
                    shutil.rmtree(old)  # an earlier review page's images
            for final in finals:
                if final != report:
                    if os.path.isdir(final) and not os.path.islink(final):  # a folder output (a page's images)
                        shutil.rmtree(final)
                    os.replace(self.path(final), final)
            if report is not None:
                os.replace(self.path(report), report)
            self.committed = True
            shutil.rmtree(self.dir, ignore_errors=True)

    def discard(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)
        for d in self.created:  # innermost first; only while empty
            try:
                os.rmdir(d)
            except OSError:
                break

    def __exit__(self, kind, exc, tb) -> None:
        if not self.committed:
            self.discard()
