"""Interrupts (Ctrl-C's SIGINT, and SIGTERM) as one exception, and the critical sections they
must not cut: a bake's outputs are moved into place all together or not at all.

:func:`install` makes both signals raise :class:`Interrupted` in the main thread (the command
line does it once). Inside :func:`deferred`, a signal is only recorded; it is raised when the
section ends, with ``completed=True``: what the section did is done in full.
"""

from __future__ import annotations

import signal

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived. A BaseException, as KeyboardInterrupt is: no ``except
    Exception`` takes it for a failure of the work.

    signum : the signal; completed : it arrived inside a critical section, which then finished.
    """

    def __init__(self, signum: int, completed: bool = False):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.completed = completed

    @property
    def exit_code(self) -> int:
        """The shell's code for a process ended by this signal: 128 + its number (130 for SIGINT)."""
        return 128 + int(self.signum)


_depth = 0  # nesting of deferred() sections (the main thread's: handlers run there only)
_pending: int | None = None
_received: int | None = None  # the first signal that arrived, even if a library swallowed its exception


def _handler(signum, frame):
    global _pending, _received
    _received = _received or signum
    if _depth:
        _pending = signum
        return
    raise Interrupted(signum)


def received() -> int | None:
    """The signal that interrupted this process, if one did (None otherwise). Some libraries
    catch every exception around their optional imports, the interruption's among them, and go
    on: this remembers it."""
    return _received


def check() -> None:
    """Raise Interrupted if a signal arrived, whether or not its exception was swallowed: call
    before work that must not follow an interruption (moving outputs into place). The signal is
    then spent."""
    global _received
    if _received is not None and not _depth:
        signum, _received = _received, None
        raise Interrupted(signum)


def clear() -> None:
    """Forget a signal that arrived: for a process that caught Interrupted and goes on (the
    command line ends instead)."""
    global _received, _pending
    _received = _pending = None


def install(*, sigint: bool = True) -> None:
    """Make SIGTERM, and SIGINT unless ``sigint`` is False (a background job's ignored SIGINT is
    kept ignored), raise :class:`Interrupted`. Call from the main thread."""
    for s in SIGNALS:
        if s == signal.SIGINT and not sigint:
            continue
        signal.signal(s, _handler)


class deferred:
    """A section no interrupt cuts short: a signal arriving inside it is raised at its end, as
    Interrupted(completed=True). Without :func:`install`, the section installs the handlers for
    its own duration (from the main thread; from other threads, where no handler runs, it only
    counts), and re-raises what arrived the way the previous handler would have."""

    def __enter__(self):
        global _depth
        import threading

        self.previous = {}
        if threading.current_thread() is threading.main_thread() and _depth == 0:
            for s in SIGNALS:
                h = signal.getsignal(s)
                if h is not _handler and h not in (signal.SIG_IGN, None):
                    self.previous[s] = h
                    signal.signal(s, _handler)
        _depth += 1
        return self

    def __exit__(self, kind, exc, tb):
        global _depth, _pending
        _depth -= 1
        for s, h in self.previous.items():
            signal.signal(s, h)
        if _depth == 0 and _pending is not None:
            signum, _pending = _pending, None
            if signum in self.previous:  # the handler that was there decides, as if it came now
                h = self.previous[signum]
                if h is signal.SIG_DFL:
                    signal.raise_signal(signum)
                elif callable(h):
                    h(signum, None)
            elif kind is None:
                raise Interrupted(signum, completed=True)
        return False
