"""`bakery batch`: many assets, each one task on Dask distributed.

Each asset is a `bakery bake` command line (built from the manifest by cli/manifest.py). A task
runs it as a child process of its Dask worker, so that whatever goes wrong in one asset (a bad
file, a native library crashing, the kernel killing it for memory) ends that asset's process and
nothing else: the task reports it, the worker carries on, and the asset's outputs are written
atomically by the bake itself, or not at all. Locally the cluster is a `LocalCluster` of `jobs`
worker processes; `scheduler` names an existing cluster instead (`dask scheduler`, `dask
worker`), whose workers must see the same paths.

An asset is up to date when its report records the same key: a hash of its resolved command
line, bakery's version, and each input file's content and modification time (so editing, or
touching, an input rebakes that asset, and nothing else does).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import signal
import subprocess
import sys
import threading
import time

from bakery.interrupts import Interrupted, deferred

KEY_FIELD = "batch"  # the report's record of the asset's key

# the bake processes this process runs (a local cluster's tasks): stopped when the batch is
_RUNNING: set = set()
_LOCK = threading.Lock()


def stop_bakes() -> None:
    """Send SIGTERM to every bake this process runs and wait for them: each removes what it
    staged and writes nothing (bakery.io.staging)."""
    with _LOCK:
        procs = list(_RUNNING)
    for p in procs:
        with contextlib.suppress(OSError):
            p.send_signal(signal.SIGTERM)
    for p in procs:
        with contextlib.suppress(OSError, subprocess.TimeoutExpired):
            p.wait(timeout=30)


@dataclasses.dataclass
class Asset:
    """One asset of a batch: its name, its command's arguments (after `bake`, or `lightmap` for a
    light-map scene), the files it reads, and where its report goes."""

    name: str
    args: list
    inputs: list
    report: str
    command: str = "bake"

    def key(self) -> str:
        from importlib.metadata import PackageNotFoundError, version

        try:
            v = version("bakery")
        except PackageNotFoundError:
            v = "dev"
        h = hashlib.sha256()
        h.update(json.dumps({"bakery": v, "command": self.command, "args": [str(a) for a in self.args]}).encode())
        for path in self.inputs:
            st = os.stat(path)
            h.update(f"\0{os.path.abspath(path)}\0{st.st_size}\0{st.st_mtime_ns}\0".encode())
            with open(path, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    h.update(block)
        return h.hexdigest()


def up_to_date(asset: Asset, key: str) -> dict | None:
    """Its report, when it records this key and every output it lists is there; else None."""
    try:
        with open(asset.report) as fh:
            report = json.load(fh)
    except (OSError, ValueError):
        return None
    recorded = report.get(KEY_FIELD, {}).get("key")
    folder = os.path.dirname(asset.report)
    outputs = report.get("outputs", {})
    ok = recorded == key and bool(outputs) and all(os.path.exists(os.path.join(folder, p)) for p in outputs.values())
    return report if ok else None


def summary_path(manifest: str) -> str:
    """The batch's summary beside its manifest, named after it: crates.toml -> crates.batch.json."""
    folder, base = os.path.split(os.path.abspath(manifest))
    return os.path.join(folder, os.path.splitext(base)[0] + ".batch.json")


def _signal_name(n: int) -> str:
    try:
        return signal.Signals(n).name
    except ValueError:
        return f"signal {n}"


def run_asset(name: str, args: list, report: str, key: str, command: str = "bake") -> dict:
    """The task: run `bakery bake ARGS` (or `bakery lightmap ARGS`) in a child process; on
    success record the key in its report (atomically). Returns {name, status, seconds,
    warnings, error}."""
    t0 = time.perf_counter()
    # --overwrite: the batch owns its outputs, and bakes an asset again only when it changed
    cmd = [sys.executable, "-m", "cli", command, *map(str, args), "--quiet", "--overwrite"]
    # the bake ends with this process, and takes a Ctrl-C of the batch (cli/entry.py)
    env = dict(os.environ, BAKERY_BATCH_PARENT=str(os.getpid()))
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    with _LOCK:
        _RUNNING.add(proc)
    try:
        stderr = proc.communicate()[1]
    finally:
        with _LOCK:
            _RUNNING.discard(proc)
    seconds = time.perf_counter() - t0
    out = {"name": name, "status": "baked", "seconds": round(seconds, 3), "warnings": [], "error": None}
    if proc.returncode in (128 + signal.SIGINT, 128 + signal.SIGTERM) or -proc.returncode in (signal.SIGINT,
                                                                                              signal.SIGTERM):
        out.update(status="interrupted", error="interrupted; nothing written")
        return out
    if proc.returncode != 0:
        lines = [ln for ln in stderr.strip().splitlines() if ln.strip()]
        if proc.returncode < 0:  # killed: a native crash, or the kernel out of memory (SIGKILL)
            why = _signal_name(-proc.returncode)
            hint = " (out of memory?)" if -proc.returncode == signal.SIGKILL else ""
            out.update(status="failed", error=f"the bake process died of {why}{hint}")
        else:
            out.update(status="failed", error=lines[-1].removeprefix("bakery: error: ") if lines else
                       f"exit status {proc.returncode}")
        return out
    try:
        with open(report) as fh:
            data = json.load(fh)
        data[KEY_FIELD] = {"key": key, "name": name}
        from bakery.io.outputs import write_json

        write_json(report, data)  # as the bake wrote it: atomically
        out["warnings"] = data.get("warnings", [])
    except (OSError, ValueError) as exc:
        out.update(status="failed", error=f"baked, but its report could not be read: {exc}")
    return out


def run(assets: list[Asset], *, jobs: int = 1, scheduler: str | None = None, keep_going: bool = True,
        echo=None) -> list[dict]:
    """Bake the assets that are not up to date on a Dask cluster; returns one result per asset,
    in manifest order (status baked, up to date, failed, interrupted, or not started).

    Interrupted (Ctrl-C, SIGTERM) stops the cluster: the assets in flight are left unwritten,
    the rest not started, and the exception carries the results (`.results`) of every asset."""
    import logging

    # Dask's own logging (cluster start and stop at INFO) stays out of a batch's output; set
    # DASK_LOGGING__DISTRIBUTED to see it
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
    from dask.distributed import Client, LocalCluster, as_completed

    if os.environ["DASK_LOGGING__DISTRIBUTED"] == "error":
        logging.getLogger("distributed").setLevel(logging.ERROR)
        # nor do the event loop's own complaints when a stopping cluster is slow: a close that
        # outlives its timeout leaves an unawaited TimeoutError, which asyncio logs when it is
        # collected ("Future exception was never retrieved"), after the batch's last line
        logging.getLogger("asyncio").setLevel(logging.CRITICAL)
        logging.getLogger("tornado.application").setLevel(logging.CRITICAL)
    echo = echo or (lambda line: None)
    results: dict[str, dict] = {}
    todo = []
    for a in assets:
        try:
            key = a.key()
        except OSError as exc:  # an input that cannot be read: this asset fails, the others go on
            what = "input" if exc.filename is None else next(
                (w for w, p in zip(("high mesh", "low mesh", "cage mesh") if a.command == "bake" else ("scene",), a.inputs)
                 if p == exc.filename), "input")
            error = (f"{what} file not found: {exc.filename}" if isinstance(exc, FileNotFoundError)
                     else f"cannot read {what} file {exc.filename}: {exc.strerror}")
            results[a.name] = {"name": a.name, "status": "failed", "seconds": 0.0, "warnings": [], "error": error}
            echo(f"{a.name}: failed: {results[a.name]['error']}")
            continue
        report = up_to_date(a, key)
        if report is not None:  # its warnings still hold
            results[a.name] = {"name": a.name, "status": "up to date", "seconds": 0.0,
                               "warnings": list(report.get("warnings", [])), "error": None}
        else:
            todo.append((a, key))
    done = len(results)
    names: dict = {}  # the futures in flight: key -> asset name
    cluster = client = None
    try:
        if not todo:
            return _in_order(assets, results)
        if scheduler is None:
            # the workers are threads of this process: each task's work is its bake process, so
            # worker processes would only add their start-up, and a Ctrl-C would reach them too
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=False, dashboard_address=None,
                                   silence_logs=logging.ERROR)
        client = Client(cluster if cluster is not None else scheduler)
        window = max(1, sum(client.nthreads().values())) if scheduler else jobs
        queue = list(todo)
        running = as_completed()
        stop = False

        def submit_next():
            a, key = queue.pop(0)
            # pure=False: every run is a bake (the key decides skipping, not Dask's cache)
            future = client.submit(run_asset, a.name, a.args, a.report, key, a.command, pure=False)
            names[future.key] = a.name
            running.add(future)

        for _ in range(min(window, len(queue))):
            submit_next()
        for future in running:
            try:
                r = future.result()
            except Exception as exc:  # noqa: BLE001 - a worker lost mid-task, or the like
                r = {"name": names[future.key], "status": "failed", "seconds": 0.0, "warnings": [],
                     "error": f"the task failed on the cluster: {type(exc).__name__}: {exc}"}
            results[r["name"]] = r
            names.pop(future.key, None)
            done += 1
            echo(f"[{done}/{len(assets)}] {r['name']}: {r['status']}"
                 + (f" in {r['seconds']:.1f} s" if r["status"] == "baked" else "")
                 + (f": {r['error']}" if r["error"] else ""))
            if r["status"] == "failed" and not keep_going:
                stop = True
            if queue and not stop:
                submit_next()
    except Interrupted as exc:
        # the assets in flight are left unwritten (their bakes are stopped: on a local cluster
        # here, on a remote one when its workers end), the rest not started; what finished is kept
        with deferred():
            stop_bakes()
        for n in names.values():
            results[n] = {"name": n, "status": "interrupted", "seconds": 0.0, "warnings": [],
                          "error": "interrupted; nothing written"}
        exc.results = _in_order(assets, results, why="the batch was interrupted")
        raise
    finally:
        with deferred():  # a second Ctrl-C does not cut the cluster's shutdown short
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
    return _in_order(assets, results)


def _in_order(assets, results: dict, why: str = "an earlier asset failed (--stop-on-error)") -> list[dict]:
    """One result per asset in manifest order; those without one did not start."""
    for a in assets:
        results.setdefault(a.name, {"name": a.name, "status": "not started", "seconds": 0.0, "warnings": [],
                                    "error": why})
    return [results[a.name] for a in assets]
