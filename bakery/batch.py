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

import dataclasses
import hashlib
import json
import os
import signal
import subprocess
import sys
import time

KEY_FIELD = "batch"  # the report's record of the asset's key


@dataclasses.dataclass
class Asset:
    """One asset of a batch: its name, its `bakery bake` arguments (after `bake`), the files it
    reads, and where its report goes."""

    name: str
    args: list
    inputs: list
    report: str

    def key(self) -> str:
        from importlib.metadata import PackageNotFoundError, version

        try:
            v = version("bakery")
        except PackageNotFoundError:
            v = "dev"
        h = hashlib.sha256()
        h.update(json.dumps({"bakery": v, "args": [str(a) for a in self.args]}).encode())
        for path in self.inputs:
            st = os.stat(path)
            h.update(f"\0{os.path.abspath(path)}\0{st.st_size}\0{st.st_mtime_ns}\0".encode())
            with open(path, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    h.update(block)
        return h.hexdigest()


def up_to_date(asset: Asset, key: str) -> bool:
    """Its report records this key, and every output the report lists is there."""
    try:
        with open(asset.report) as fh:
            report = json.load(fh)
    except (OSError, ValueError):
        return False
    recorded = report.get(KEY_FIELD, {}).get("key")
    folder = os.path.dirname(asset.report)
    outputs = report.get("outputs", {})
    return recorded == key and bool(outputs) and all(os.path.exists(os.path.join(folder, p)) for p in outputs.values())


def _signal_name(n: int) -> str:
    try:
        return signal.Signals(n).name
    except ValueError:
        return f"signal {n}"


def run_asset(name: str, args: list, report: str, key: str) -> dict:
    """The task: run `bakery bake ARGS` in a child process; on success record the key in its
    report (atomically). Returns {name, status, seconds, warnings, error}."""
    t0 = time.perf_counter()
    # --overwrite: the batch owns its outputs, and bakes an asset again only when it changed
    cmd = [sys.executable, "-m", "cli.main", "bake", *map(str, args), "--quiet", "--overwrite"]
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seconds = time.perf_counter() - t0
    out = {"name": name, "status": "baked", "seconds": round(seconds, 3), "warnings": [], "error": None}
    if proc.returncode != 0:
        lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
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
        from .outputs import write_json

        write_json(report, data)  # as the bake wrote it: atomically
        out["warnings"] = data.get("warnings", [])
    except (OSError, ValueError) as exc:
        out.update(status="failed", error=f"baked, but its report could not be read: {exc}")
    return out


def run(assets: list[Asset], *, jobs: int = 1, scheduler: str | None = None, keep_going: bool = True,
        echo=None) -> list[dict]:
    """Bake the assets that are not up to date on a Dask cluster; returns one result per asset,
    in manifest order (status baked, up to date, failed, or not started)."""
    import logging

    # Dask's own logging (cluster start and stop at INFO) stays out of a batch's output; set
    # DASK_LOGGING__DISTRIBUTED to see it
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
    from dask.distributed import Client, LocalCluster, as_completed

    if os.environ["DASK_LOGGING__DISTRIBUTED"] == "error":
        logging.getLogger("distributed").setLevel(logging.ERROR)
    echo = echo or (lambda line: None)
    results: dict[str, dict] = {}
    todo = []
    for a in assets:
        try:
            key = a.key()
        except OSError as exc:  # an input that cannot be read: this asset fails, the others go on
            results[a.name] = {"name": a.name, "status": "failed", "seconds": 0.0, "warnings": [],
                               "error": f"cannot read {exc.filename}: {exc.strerror}"}
            echo(f"{a.name}: failed: {results[a.name]['error']}")
            continue
        if up_to_date(a, key):
            results[a.name] = {"name": a.name, "status": "up to date", "seconds": 0.0, "warnings": [], "error": None}
        else:
            todo.append((a, key))
    done = len(results)
    if todo:
        cluster = None
        if scheduler is None:
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
        client = Client(cluster if cluster is not None else scheduler)
        try:
            window = max(1, sum(client.nthreads().values())) if scheduler else jobs
            queue = list(todo)
            running = as_completed()
            stop = False

            names = {}

            def submit_next():
                a, key = queue.pop(0)
                # pure=False: every run is a bake (the key decides skipping, not Dask's cache)
                future = client.submit(run_asset, a.name, a.args, a.report, key, pure=False)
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
                done += 1
                echo(f"[{done}/{len(assets)}] {r['name']}: {r['status']}"
                     + (f" in {r['seconds']:.1f} s" if r["status"] == "baked" else "")
                     + (f": {r['error']}" if r["error"] else ""))
                if r["status"] == "failed" and not keep_going:
                    stop = True
                if queue and not stop:
                    submit_next()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    for a in assets:
        results.setdefault(a.name, {"name": a.name, "status": "not started", "seconds": 0.0, "warnings": [],
                                    "error": "an earlier asset failed (--stop-on-error)"})
    return [results[a.name] for a in assets]
