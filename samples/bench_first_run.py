#!/usr/bin/env python3
"""A newcomer's first `bakery demo`: wall time with numba's cache empty (as after `pip install`
in a fresh venv), then the runs after
it once the background compile has finished, and, for comparison, a first run that compiles the
preview's loops in-process (BAKERY_NO_WARMUP=1, what every first run did before). Prints the
manual's table.

Run by hand: python samples/bench_first_run.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time


def demo(cwd: str, env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "cli", "demo", os.path.join(cwd, f"d{time.time_ns()}"), "-q"], env=env,
                   check=True)
    return time.perf_counter() - t0


def wait_for_warmup(timeout: float = 300.0) -> float:
    """Seconds until no background compile (bakery-warm) runs any more."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout:
        r = subprocess.run(["pgrep", "-f", "bakery-warm-"], capture_output=True, text=True)
        if not r.stdout.strip():
            return time.perf_counter() - t0
        time.sleep(1.0)
    return timeout


def main() -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        def fresh():
            # numba's cache in an empty folder, as after `pip install` in a fresh venv (pip compiles
            # the Python bytecode when it installs, so that cache is warm there too)
            return dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(dir=tmp))

        env = fresh()
        first = demo(tmp, env)
        waited = wait_for_warmup()
        seconds = [demo(tmp, env) for _ in range(2)]
        rows.append(("first `bakery demo`, nothing cached", first))
        rows.append(("the background compile, after it", waited))
        rows.append(("the runs after (best of 2)", min(seconds)))
        env = fresh() | {"BAKERY_NO_WARMUP": "1"}
        rows.append(("first run compiling in-process (BAKERY_NO_WARMUP=1)", demo(tmp, env)))
    print("## The first run (a fresh install's caches)\n")
    print("| run | wall s |\n|---|---|")
    for name, s in rows:
        print(f"| {name} | {s:.1f} |")
    print()


if __name__ == "__main__":
    main()
