"""`bakery bench`: the speed/accuracy trade of every knob that trades, measured on scenes whose
answer is known, so a user can pick a point on the curve (and see where the presets sit).

Each setting is one `bakery bake` process, timed all-in (start to exit) with its peak resident
memory; its errors are read back from the files it wrote, as a user would get them:

- trade scene (scenes.TradeScene, detail finer than a texel; truth = the footprint average):
  --res x --supersample (normal mean / p99 degrees, height mean error), and --mip-mode (the
  error of mip levels 1-3 against the truth at their own size);
- hard-edge scene (a rounded box over a 12-triangle cube; truth = the analytic smooth
  projection): --ray-normals;
- trench (closed-form ambient occlusion): --ao-rays (RMS error);
- bumpy sphere (the demo's kind of asset, analytic normals), the low made by bakery:
  --ratio and --order (mean degrees of the map decoded with the low's own frames).

Writes trade.csv (one row per setting) and, with matplotlib (`pip install 'bakery[plot]'`),
trade.png: error against time, log-log, one panel per scene, presets marked.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import shutil
import subprocess
import sys
import time

import numpy as np

from bakery.presets import PRESETS

FIELDS = ["scene", "knob", "setting", "res", "supersample", "mip_mode", "ray_normals", "ao_rays", "ratio", "order",
          "time_s", "peak_mib", "normal_mean_deg", "normal_p99_deg", "height_mean_err", "ao_rms", "flat_mean_deg", "presets"]


@dataclasses.dataclass
class Setting:
    scene: str
    knob: str
    res: int
    supersample: int = 1
    mip_mode: str = ""
    ray_normals: str = "smooth"
    ao_rays: int | None = None
    ratio: float | None = None
    order: str = ""

    def label(self) -> str:
        parts = {"res": self.res, "supersample": self.supersample, "mip-mode": self.mip_mode,
                 "ray-normals": self.ray_normals if self.scene == "hard_edge" else "", "ao-rays": self.ao_rays,
                 "ratio": self.ratio, "order": self.order}
        return " ".join(f"--{k} {v}" for k, v in parts.items() if v not in ("", None))


def grid(quick: bool) -> list[Setting]:
    """The settings measured: each knob where it trades."""
    out = []
    resolutions, ks = ((256, 512), (1, 2, 4)) if quick else ((256, 512, 1024, 2048), (1, 2, 4, 8))
    for res in resolutions:
        for k in ks:
            if res * k <= (2048 if quick else 8192) and not (res == 2048 and k == 8):
                out.append(Setting("trade", "supersample", res, k))
    mip_res = 256 if quick else 1024
    for mode in ("filter", "rebake"):
        out.append(Setting("trade", "mip_mode", mip_res, 1, mip_mode=mode))
    for rn in ("smooth", "low"):
        out.append(Setting("hard_edge", "ray_normals", 256 if quick else 1024, ray_normals=rn))
    for rays in ((4, 16, 64) if quick else (4, 16, 64, 256, 1024)):
        out.append(Setting("trench", "ao_rays", 64 if quick else 256, ao_rays=rays))
    for ratio, order in (((0.02, "simplify-first"),) if quick else
                         ((0.005, "simplify-first"), (0.01, "simplify-first"), (0.02, "simplify-first"),
                          (0.05, "simplify-first"), (0.01, "uv-first"), (0.02, "uv-first"))):
        out.append(Setting("sphere", "ratio_order", 256 if quick else 1024, ratio=ratio, order=order))
    return out


# -- scenes -------------------------------------------------------------------------------------------

def _write_scenes(folder: str, quick: bool) -> dict:
    from bakery.mesh import save_obj, save_ply
    from bakery.scenes.analytic import BumpySphere, RoundedBox, TradeScene, Trench, cube_sphere, hard_cube

    os.makedirs(folder, exist_ok=True)
    paths = {}
    trade = TradeScene()
    paths["trade"] = (os.path.join(folder, "trade_high.ply"), os.path.join(folder, "trade_low.obj"))
    save_ply(paths["trade"][0], trade.high())
    save_obj(paths["trade"][1], trade.low())
    box = RoundedBox()
    paths["hard_edge"] = (os.path.join(folder, "box_high.ply"), os.path.join(folder, "box_low.obj"))
    save_ply(paths["hard_edge"][0], box.mesh(24, 8) if quick else box.mesh())
    save_obj(paths["hard_edge"][1], hard_cube())
    trench = Trench(1.0)
    paths["trench"] = (os.path.join(folder, "trench_high.obj"), os.path.join(folder, "trench_low.obj"))
    save_obj(paths["trench"][0], trench.high())
    save_obj(paths["trench"][1], trench.low())
    d, faces = cube_sphere(40 if quick else 92)
    paths["sphere"] = (os.path.join(folder, "sphere_high.ply"), None)
    save_ply(paths["sphere"][0], BumpySphere().mesh(d, faces))
    return paths


def _bake(setting: Setting, paths: dict, out: str) -> tuple[float, float]:
    """Run the setting's `bakery bake`: (wall seconds, peak MiB)."""
    high, low = paths[setting.scene]
    cmd = ["bake", high, "-o", out, "--res", str(setting.res), "--overwrite", "--quiet",
           "--supersample", str(setting.supersample)]
    if low is not None:
        cmd += ["--low", low]
    if setting.scene == "trade":
        cmd += ["--front", "0.1", "--rear", "0.1", "--padding", "0"]
    if setting.mip_mode:
        cmd += ["--mips", "--mip-mode", setting.mip_mode]
    if setting.scene == "hard_edge":
        cmd += ["--front", "0.1", "--rear", "0.3", "--ray-normals", setting.ray_normals, "--format", "exr"]
    if setting.scene == "trench":
        cmd += ["--maps", "ao", "--ao-rays", str(setting.ao_rays), "--ao-distance", "1000", "--front", "0.01",
                "--rear", "0.01", "--padding", "0"]
    if setting.scene == "sphere":
        cmd += ["--ratio", str(setting.ratio), "--order", setting.order, "--format", "exr"]
    return timed_run(cmd, scratch=os.path.dirname(out))


def timed_run(args: list[str], *, scratch: str) -> tuple[float, float]:
    """Run `bakery ARGS...` as a fresh process: (wall seconds, peak resident MiB of that process
    alone). Raises RuntimeError with its error line when it fails. The benchmark scripts in
    samples/ use this too. scratch : a folder for the peak-memory file."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    peak_file = os.path.join(scratch, f"peak-{os.getpid()}.txt")
    env["BAKERY_PEAK_FILE"] = peak_file
    cmd = [sys.executable, "-m", "cli.measure", *map(str, args)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode()
    proc.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"bakery {' '.join(map(str, args[:2]))} failed: {err.strip()}")
    try:
        with open(peak_file) as fh:
            return wall, float(fh.read()) / 1024.0
    except (OSError, ValueError):  # no /proc: the rusage peak (which counts the forked parent's pages)
        return wall, usage.ru_maxrss / 1024.0
    finally:
        if os.path.exists(peak_file):
            os.remove(peak_file)


# -- errors --------------------------------------------------------------------------------------------

def _normal_file(out: str) -> str:
    for name in ("normal.png", "normal.exr"):
        if os.path.exists(os.path.join(out, name)):
            return os.path.join(out, name)
    raise FileNotFoundError(f"no normal map in {out}")


def _read_normals(path: str) -> np.ndarray:
    from bakery.conventions import decode_normal
    from bakery.io.imageio import read_image

    img, _ = read_image(path)
    n = decode_normal(img[..., :3])
    return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)


def _trade_errors(setting: Setting, out: str, scene) -> dict:
    from bakery.bake.verify import angle_deg
    from bakery.io.imageio import read_image

    if setting.mip_mode:
        # levels 1..3 against the truth at their own size (level 0 is the supersample rows' business)
        errs = []
        for lvl in (1, 2, 3):
            n = _read_normals(os.path.join(out, f"normal_mip{lvl}.png"))
            truth, _ = scene.truth(*n.shape[:2])
            errs.append(angle_deg(n, truth).ravel())
        e = np.concatenate(errs)
        return {"normal_mean_deg": float(e.mean()), "normal_p99_deg": float(np.percentile(e, 99))}
    n = _read_normals(_normal_file(out))
    truth_n, truth_h = scene.truth(*n.shape[:2])
    e = angle_deg(n, truth_n)
    h, _ = read_image(os.path.join(out, "height.exr"))
    return {"normal_mean_deg": float(e.mean()), "normal_p99_deg": float(np.percentile(e, 99)),
            "height_mean_err": float(np.abs(h[..., 0] - truth_h).mean())}


def _hard_edge_errors(out: str, paths: dict) -> dict:
    from bakery.bake.verify import angle_deg, decode_map, smooth_projection
    from bakery.mesh import load_mesh
    from bakery.scenes.analytic import RoundedBox

    low = load_mesh(paths["hard_edge"][1])
    n = _read_normals(_normal_file(out))
    proj = smooth_projection(low, RoundedBox(), *n.shape[:2])
    world = decode_map(proj.frames, n)
    e = angle_deg(world, proj.normal)
    return {"normal_mean_deg": float(e.mean()), "normal_p99_deg": float(np.percentile(e, 99))}


def _ao_errors(out: str) -> dict:
    from bakery.conventions import texel_centers_uv
    from bakery.io.imageio import read_image
    from bakery.scenes.analytic import Trench

    ao, _ = read_image(os.path.join(out, "ao.png"))
    _, v = texel_centers_uv(ao.shape[0], ao.shape[1])
    truth = Trench(1.0).ao(v)[:, None]
    return {"ao_rms": float(np.sqrt(np.mean((ao[..., 0] - truth) ** 2)))}


def _sphere_errors(out: str) -> dict:
    from bakery.bake.verify import angle_deg, decode_map, flat_map, texel_frames
    from bakery.mesh import load_mesh
    from bakery.scenes.analytic import BumpySphere

    surface = BumpySphere()
    low = load_mesh(os.path.join(out, "low.obj"))
    n = _read_normals(_normal_file(out))
    fr = texel_frames(low, *n.shape[:2])
    truth = surface.normal(fr.position + surface.intersect(fr.position, fr.normal)[:, None] * fr.normal)
    e = angle_deg(decode_map(fr, n), truth)
    # the low's own shading error (a flat map): what --ratio and --order trade
    return {"normal_mean_deg": float(e.mean()), "normal_p99_deg": float(np.percentile(e, 99)),
            "flat_mean_deg": float(angle_deg(flat_map(fr), truth).mean())}


def _errors(setting: Setting, out: str, paths: dict, trade_scene) -> dict:
    if setting.scene == "trade":
        return _trade_errors(setting, out, trade_scene)
    if setting.scene == "hard_edge":
        return _hard_edge_errors(out, paths)
    if setting.scene == "trench":
        return _ao_errors(out)
    return _sphere_errors(out)


def preset_names(setting: Setting) -> list[str]:
    """The presets whose values this setting has (on the knob it varies)."""
    names = []
    for name, p in PRESETS.items():
        if setting.knob == "supersample" and p["supersample"] == setting.supersample:
            names.append(name)
        elif setting.knob == "mip_mode" and p["mip_mode"] == setting.mip_mode:
            names.append(name)
        elif setting.knob == "ao_rays" and p["ao_rays"] == setting.ao_rays:
            names.append(name)
        elif setting.knob == "ray_normals" and p["ray_normals"] == setting.ray_normals:
            names.append(name)
        elif setting.knob == "ratio_order" and (p["ratio"], p["order"]) == (setting.ratio, setting.order):
            names.append(name)
    return names


# -- the run -------------------------------------------------------------------------------------------

def run(folder: str, *, quick: bool = False, echo=print) -> list[dict]:
    """Measure the grid, write folder/trade.csv (and trade.png when matplotlib is there); returns the rows."""
    from bakery.scenes.analytic import TradeScene

    os.makedirs(folder, exist_ok=True)
    work = os.path.join(folder, "work")
    paths = _write_scenes(os.path.join(work, "scenes"), quick)
    trade_scene = TradeScene()
    rows = []
    settings = grid(quick)
    try:
        _bake(settings[0], paths, os.path.join(work, "out"))  # warm-up (file cache, imports): not recorded
        for i, s in enumerate(settings):
            out = os.path.join(work, "out")
            runs = [_bake(s, paths, out) for _ in range(1 if quick else 2)]  # the faster of two: less noise
            wall, rss = min(runs)
            row = {f: "" for f in FIELDS}
            row.update(scene=s.scene, knob=s.knob, setting=s.label(), res=s.res, supersample=s.supersample,
                       mip_mode=s.mip_mode, ray_normals=s.ray_normals, ao_rays=s.ao_rays or "",
                       ratio=s.ratio or "", order=s.order, time_s=round(wall, 3), peak_mib=round(rss),
                       presets=" ".join(preset_names(s)))
            row.update({k: float(f"{v:.5g}") for k, v in _errors(s, out, paths, trade_scene).items()})
            rows.append(row)
            echo(f"[{i + 1}/{len(settings)}] {s.scene}: {s.label()}: {wall:.2f} s, "
                 + ", ".join(f"{k} {row[k]}" for k in ("normal_mean_deg", "height_mean_err", "ao_rms") if row[k] != ""))
            shutil.rmtree(out, ignore_errors=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    _atomic_csv(os.path.join(folder, "trade.csv"), rows)
    plot(rows, os.path.join(folder, "trade.png"))
    return rows


def _atomic_csv(path: str, rows: list[dict]) -> None:
    import io

    from bakery.mesh import _atomic_write

    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=FIELDS)
    w.writeheader()
    w.writerows(rows)
    _atomic_write(path, [buf.getvalue().encode()])


def table(rows: list[dict]) -> str:
    """The rows as a Markdown table (the manual's, docs/trade.md)."""
    cols = ["scene", "setting", "time_s", "peak_mib", "normal_mean_deg", "normal_p99_deg", "height_mean_err",
            "ao_rms", "flat_mean_deg", "presets"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(str(r[c]) for c in cols) + " |")
    return "\n".join(lines)


def plot(rows: list[dict], path: str) -> bool:
    """trade.png: error against time (log-log), one panel per scene, presets marked. False (and
    nothing written) without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import matplotlib.ticker
    except ImportError:
        return False
    panels = [("trade", "normal_mean_deg", "trade scene: normal error (deg)", "res"),
              ("hard_edge", "normal_mean_deg", "hard edges: normal error (deg)", "ray_normals"),
              ("trench", "ao_rms", "trench: AO RMS error", "knob"),
              ("sphere", "flat_mean_deg", "generated low: its own shading error, flat map (deg)", "order")]
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    axes = axes.ravel()
    colors = {"draft": "tab:green", "balanced": "tab:blue", "production": "tab:red"}
    sizes = {"draft": 8, "balanced": 12, "production": 16}  # nested squares where presets share a point
    for ax, (scene, metric, title, series) in zip(axes, panels):
        sub = [r for r in rows if r["scene"] == scene and r[metric] != ""]
        groups = {}
        for r in sub:
            key = f"mips {r['mip_mode']}" if r["knob"] == "mip_mode" else f"{series} {r[series]}"
            groups.setdefault(key, []).append(r)
        for key, rs in groups.items():
            ax.plot([r["time_s"] for r in rs], [max(r[metric], 1e-6) for r in rs], "o-", label=key, alpha=0.8)
            for r in rs:
                tag = {"trade": f"K{r['supersample']}", "trench": f"{r['ao_rays']}", "sphere": f"{r['ratio']}"}.get(scene)
                if tag and r["knob"] != "mip_mode":
                    ax.annotate(tag, (r["time_s"], max(r[metric], 1e-6)), fontsize=7, xytext=(3, 3),
                                textcoords="offset points")
        for r in sub:
            for name in str(r["presets"]).split():
                ax.plot(r["time_s"], max(r[metric], 1e-6), "s", ms=sizes.get(name, 10), mfc="none",
                        mec=colors.get(name, "k"), mew=1.8)
        for name, c in colors.items():
            ax.plot([], [], "s", ms=sizes[name], mfc="none", mec=c, mew=1.8, label=f"preset {name}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis in (ax.xaxis, ax.yaxis):  # plain numbers, not powers of ten, on short log ranges
            axis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
            axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("all-in time (s)")
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    tmp = path + ".tmp-bench.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return True
