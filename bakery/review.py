"""The review page: one static HTML file (its CSS and JavaScript inside it, no network) and, beside
it, a folder of the images it shows (NAME.html, NAME_files/): every map of every bake as a
thumbnail (EXR maps through a tone-mapped PNG), the compare sheet, the misses map and fraction,
the error figures, the preset and settings, the times, the warnings; for a batch, a table of all
its assets (sortable, failed first, a filter box); a turntable viewer for the frames of
`bakery preview --turntable` found beside a bake; `bakery bench`'s trade plot when present.

It reads what is there and never fails on what is not: a folder of an older version's bake, a
missing report or map, an unreadable image; each is named on the page.
"""

from __future__ import annotations

import glob
import html
import json
import os
import re
import shutil
import tempfile

import numpy as np

THUMB = 160  # the thumbnails' longest side, pixels
IMAGE_SUFFIXES = (".png", ".exr", ".tif", ".tiff", ".jpg", ".jpeg")


# -- what there is ---------------------------------------------------------------------------------

def _read_json(path: str):
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def _bake_asset(folder: str, name: str | None = None, row: dict | None = None) -> dict:
    """One asset: a bake's folder (its report.json, or NAME_report.json) and its batch row."""
    reports = sorted(glob.glob(os.path.join(folder, "*report.json")))
    report_path = reports[0] if reports else None
    report = _read_json(report_path) if report_path else None
    missing = []
    if not os.path.isdir(folder):
        missing.append(f"the folder {folder}")
    elif report_path is None:
        missing.append("report.json")
    elif report is None:
        missing.append(f"{os.path.basename(report_path)} (unreadable)")
    report = report if isinstance(report, dict) else {}
    outputs = report.get("outputs") if isinstance(report.get("outputs"), dict) else {}
    images = []
    for key, fname in outputs.items():
        if not isinstance(fname, str) or not fname.lower().endswith(IMAGE_SUFFIXES) or key.startswith("preview"):
            continue
        path = os.path.join(folder, fname)
        if os.path.isfile(path):
            images.append((key, path))
        else:
            missing.append(fname)
    if not outputs and os.path.isdir(folder):  # no report to list them: the images there are
        for path in sorted(glob.glob(os.path.join(folder, "*"))):
            if path.lower().endswith(IMAGE_SUFFIXES) and not re.search(r"(preview|_\d{3})\.png$", path):
                images.append((os.path.splitext(os.path.basename(path))[0], path))
    sheet = outputs.get("preview") if isinstance(outputs.get("preview"), str) else None
    sheet = os.path.join(folder, sheet) if sheet else None
    if sheet and not os.path.isfile(sheet):
        missing.append(os.path.basename(sheet))
        sheet = None
    if sheet is None and os.path.isfile(os.path.join(folder, "preview.png")):
        sheet = os.path.join(folder, "preview.png")
    frames = sorted(glob.glob(os.path.join(folder, "*_[0-9][0-9][0-9].png")))
    counts = report.get("counts", {}) if isinstance(report.get("counts"), dict) else {}
    texels = counts.get("texels") or 0
    misses = counts.get("misses")
    preview = report.get("preview") if isinstance(report.get("preview"), dict) else _read_json(
        os.path.join(folder, "preview.json")) or {}
    angle = preview.get("angle_deg", {}) if isinstance(preview, dict) else {}
    timings = report.get("timings", {}) if isinstance(report.get("timings"), dict) else {}
    row = row or {}
    status = row.get("status") or ("baked" if report else "missing")
    own = os.path.basename(os.path.normpath(folder))
    if own.startswith(".bakery-staging-"):  # a bake's page made before its files move into place
        own = os.path.basename(os.path.dirname(os.path.normpath(folder)))
    return {
        "name": name or own,
        "folder": folder,
        "status": status,
        "error": row.get("error") or (None if report else "no report.json: not a finished bake"),
        "seconds": float(row.get("seconds") or sum(v for v in timings.values() if isinstance(v, (int, float)))),
        "misses": None if misses is None or not texels else float(misses) / float(texels),
        "angle": {k: angle.get(k) for k in ("mean", "p95", "max") if isinstance(angle.get(k), (int, float))},
        "warnings": list(row.get("warnings") or report.get("warnings") or []),
        "settings": report.get("settings", {}),
        "timings": timings,
        "images": images,
        "sheet": sheet,
        "frames": frames,
        "missing": missing,
        "version": (report.get("bakery") or {}).get("version") if isinstance(report.get("bakery"), dict) else None,
    }


def collect(paths: list[str]) -> tuple[list[dict], list[str], list[str]]:
    """(assets, bench plots, notes) of the given folders or batch summaries: a bake's folder; a
    batch's summary (NAME.batch.json) or the folder holding it; a folder of bake folders; a
    `bakery bench` folder (trade.png)."""
    assets, plots, notes = [], [], []
    for p in paths:
        p = os.path.abspath(p)
        summaries = [p] if p.endswith(".batch.json") else sorted(glob.glob(os.path.join(p, "*.batch.json")))
        if summaries:
            for s in summaries:
                assets += _batch_assets(s, notes)
        elif glob.glob(os.path.join(p, "*report.json")):
            assets.append(_bake_asset(p))
        elif os.path.isdir(p):
            subs = [d for d in sorted(glob.glob(os.path.join(p, "*"))) if glob.glob(os.path.join(d, "*report.json"))]
            assets += [_bake_asset(d) for d in subs]
            if not subs and not os.path.isfile(os.path.join(p, "trade.png")):
                notes.append(f"{p}: no bake, batch summary or bench results in it")
        else:
            notes.append(f"{p}: not there")
        if os.path.isdir(p) and os.path.isfile(os.path.join(p, "trade.png")):
            plots.append(os.path.join(p, "trade.png"))
    return assets, plots, notes


def _batch_assets(summary_path: str, notes: list) -> list[dict]:
    data = _read_json(summary_path)
    if not isinstance(data, dict) or not isinstance(data.get("assets"), list):
        notes.append(f"{summary_path}: unreadable batch summary")
        return []
    base = os.path.dirname(summary_path)
    out = []
    for row in data["assets"]:
        if not isinstance(row, dict) or "name" not in row:
            continue
        folder = row.get("out") or os.path.join(base, "out", str(row["name"]))
        out.append(_bake_asset(folder, name=str(row["name"]), row=row))
    return out


# -- images ----------------------------------------------------------------------------------------

def _display(path: str) -> np.ndarray | None:
    """(h, w, 3) float32 0..1 to show an image file: PNG / TIFF as they are (the first three
    channels, grey repeated), EXR tone-mapped (its 1st to 99th percentile to black..white;
    linear, then sRGB-encoded). None if it cannot be read."""
    from bakery.io.imageio import read_image

    try:
        img, _ = read_image(path)
    except Exception:  # noqa: BLE001 - an unreadable image is named on the page, not fatal
        return None
    img = np.asarray(img, np.float32)
    if img.ndim == 2:
        img = img[:, :, None]
    img = img[:, :, :3] if img.shape[2] >= 3 else np.repeat(img[:, :, :1], 3, axis=2)
    img = np.where(np.isfinite(img), img, 0.0)
    if path.lower().endswith(".exr"):
        lo, hi = np.percentile(img, [1, 99]) if img.size else (0.0, 1.0)
        img = np.clip((img - lo) / (hi - lo), 0.0, 1.0) if hi > lo else np.zeros_like(img)
        from bakery.bake.mips import linear_to_srgb

        img = linear_to_srgb(img).astype(np.float32)
    return np.clip(img, 0.0, 1.0)


def _thumbnail(img: np.ndarray, size: int = THUMB) -> np.ndarray:
    h, w = img.shape[:2]
    k = max(1, -(-max(h, w) // size))
    H, W = h // k * k or h, w // k * k or w
    if k > 1 and H >= k and W >= k:
        img = img[:H, :W].reshape(H // k, k, W // k, k, -1).mean(axis=(1, 3))
    return img


class _Files:
    """The page's image folder: thumbnails and tone-mapped full sizes, names unique."""

    def __init__(self, folder: str, prefix: str):
        self.folder, self.prefix = folder, prefix
        self.used: set[str] = set()

    def _name(self, stem: str) -> str:
        stem = re.sub(r"[^A-Za-z0-9._-]+", "_", stem)[:80] or "image"
        name, i = stem, 1
        while name in self.used:
            i += 1
            name = f"{stem}_{i}"
        self.used.add(name)
        return name

    def add(self, path: str, stem: str) -> dict | None:
        """{thumb, full, w, h} (relative to the page), or None when the image cannot be read."""
        from bakery.io.imageio import write_image

        img = _display(path)
        if img is None:
            return None
        name = self._name(stem)
        thumb = _thumbnail(img)
        write_image(os.path.join(self.folder, name + "_thumb.png"), thumb, bits=8, linear=False)
        full = None  # the image itself, linked where it is
        if path.lower().endswith(".exr"):  # the browser cannot show EXR: a PNG of it, full size
            write_image(os.path.join(self.folder, name + ".png"), img, bits=8, linear=False)
            full = os.path.join(self.prefix, name + ".png")
        return {"thumb": os.path.join(self.prefix, name + "_thumb.png"), "full": full, "w": int(thumb.shape[1]),
                "h": int(thumb.shape[0])}


# -- the page --------------------------------------------------------------------------------------

def write_review(paths: list[str], out: str, *, title: str | None = None) -> dict:
    """Write the review page `out` (.html) and its folder of images, atomically (both made in a
    temporary place beside them, then moved in). Returns {assets, missing, notes, page}."""
    out = os.path.abspath(out)
    folder = os.path.dirname(out)
    os.makedirs(folder, exist_ok=True)
    stem = os.path.splitext(os.path.basename(out))[0]
    files_name = stem + "_files"
    assets, plots, notes = collect(paths)
    tmp = tempfile.mkdtemp(prefix=f".{stem}.", dir=folder)
    try:
        files = _Files(os.path.join(tmp, files_name), files_name)
        os.makedirs(files.folder)
        page = _page(assets, plots, notes, files, folder, title or "bakery review")
        with open(os.path.join(tmp, stem + ".html"), "w", encoding="utf-8") as fh:
            fh.write(page)
        final_files = os.path.join(folder, files_name)
        if os.path.isdir(final_files):
            shutil.rmtree(final_files)
        os.replace(files.folder, final_files)
        os.replace(os.path.join(tmp, stem + ".html"), out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {"assets": len(assets), "missing": sum(len(a["missing"]) for a in assets), "notes": notes, "page": out}


def _rel(path: str, base: str) -> str:
    return os.path.relpath(path, base).replace(os.sep, "/")


def _fmt(x, digits=3, suffix=""):
    return "" if x is None else f"{x:.{digits}f}{suffix}"


_ORDER = {"failed": 0, "interrupted": 1, "not started": 2, "missing": 3, "baked": 4, "up to date": 5}


def _page(assets, plots, notes, files, base, title) -> str:
    e = html.escape
    assets = sorted(assets, key=lambda a: (_ORDER.get(a["status"], 3), a["name"]))  # failed first
    counts = {}
    for a in assets:
        counts[a["status"]] = counts.get(a["status"], 0) + 1
    rows, sections = [], []
    for i, a in enumerate(assets):
        aid = f"a{i}"
        ang = a["angle"]
        rows.append(
            f'<tr data-name="{e(a["name"].lower())}" class="st-{e(a["status"].replace(" ", "-"))}">'
            f'<td data-v="{e(a["name"].lower())}"><a href="#{aid}">{e(a["name"])}</a></td>'
            f'<td data-v="{_ORDER.get(a["status"], 3)}">{e(a["status"])}</td>'
            f'<td data-v="{ang.get("mean", -1)}">{_fmt(ang.get("mean"))}</td>'
            f'<td data-v="{ang.get("p95", -1)}">{_fmt(ang.get("p95"))}</td>'
            f'<td data-v="{-1 if a["misses"] is None else a["misses"]}">'
            f'{"" if a["misses"] is None else _fmt(100 * a["misses"], 2, " %")}</td>'
            f'<td data-v="{a["seconds"]}">{a["seconds"]:.1f}</td>'
            f'<td data-v="{len(a["warnings"])}">{len(a["warnings"])}</td>'
            f'<td class="err">{e(a["error"] or "")}</td></tr>')
        sections.append(_asset_section(a, aid, files, base))
    table = (
        '<table id="assets"><thead><tr>'
        '<th data-k="0">asset</th><th data-k="1">status</th><th data-k="2" data-desc="1">error mean °</th>'
        '<th data-k="3" data-desc="1">error p95 °</th><th data-k="4" data-desc="1">misses</th>'
        '<th data-k="5" data-desc="1">time s</th><th data-k="6" data-desc="1">warnings</th><th>error</th>'
        '</tr></thead><tbody>' + "".join(rows) + "</tbody></table>")
    bench = ""
    for p in plots:
        got = files.add(p, "trade")
        if got:
            bench += (f'<section class="bench"><h2>bakery bench: the speed/accuracy trade</h2>'
                      f'<a href="{e(_rel(p, base))}"><img src="{e(got["thumb"])}" width="{got["w"]}" '
                      f'height="{got["h"]}" alt="trade plot"></a></section>')
    note = "".join(f"<li>{e(n)}</li>" for n in notes)
    summary = ", ".join(f"{n} {e(s)}" for s, n in sorted(counts.items(), key=lambda kv: _ORDER.get(kv[0], 3)))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width">
<title>{e(title)}</title><style>{_CSS}</style></head>
<body><header><h1>{e(title)}</h1><p>{len(assets)} assets: {summary or "none"}</p>
<input id="filter" type="search" placeholder="filter assets by name" aria-label="filter assets by name"></header>
{"<ul class='notes'>" + note + "</ul>" if note else ""}
{table}
{"".join(sections)}
{bench}
<script>{_JS}</script></body></html>
"""


def _asset_section(a: dict, aid: str, files: _Files, base: str) -> str:
    e = html.escape
    parts = [f'<section class="asset st-{e(a["status"].replace(" ", "-"))}" id="{aid}" '
             f'data-name="{e(a["name"].lower())}"><h2>{e(a["name"])} <span class="status">{e(a["status"])}</span></h2>']
    if a["error"]:
        parts.append(f'<p class="err">{e(a["error"])}</p>')
    figures = []
    if a["angle"]:
        figures.append("normal error vs the high: " + ", ".join(f"{k} {v:.3f}°" for k, v in a["angle"].items()))
    if a["misses"] is not None:
        figures.append(f"misses {100 * a['misses']:.2f} % of the texels")
    figures.append(f"time {a['seconds']:.2f} s")
    quality = (a["settings"] or {}).get("quality")
    if quality:
        figures.append("preset " + e(str(quality.get("preset", quality) if isinstance(quality, dict) else quality)))
    if a["version"]:
        figures.append(f"bakery {e(str(a['version']))}")
    parts.append("<p class='fig'>" + " · ".join(figures) + "</p>")
    if a["missing"]:
        parts.append("<p class='missing'>missing: " + ", ".join(e(m) for m in a["missing"]) + "</p>")
    if a["warnings"]:
        parts.append("<ul class='warn'>" + "".join(f"<li>{e(str(w))}</li>" for w in a["warnings"]) + "</ul>")
    tiles = []
    key = re.sub(r"[^A-Za-z0-9]+", "_", a["name"])
    for label, path in ([("compare sheet", a["sheet"])] if a["sheet"] else []) + list(a["images"]):
        got = files.add(path, f"{key}_{label}")
        if got is None:
            tiles.append(f'<figure class="bad"><figcaption>{e(label)}: cannot be read</figcaption></figure>')
            continue
        href = got["full"] or _rel(path, base)
        cls = ' class="sheet"' if label == "compare sheet" else ""
        tiles.append(f'<figure{cls}><a href="{e(href)}"><img src="{e(got["thumb"])}" width="{got["w"]}" '
                     f'height="{got["h"]}" alt="{e(label)}" loading="lazy"></a><figcaption>{e(label)}</figcaption>'
                     "</figure>")
    if tiles:
        parts.append("<div class='maps'>" + "".join(tiles) + "</div>")
    if a["frames"]:
        srcs = [_rel(f, base) for f in a["frames"]]
        parts.append(f'<div class="turntable" data-frames="{e(json.dumps(srcs))}"><img src="{e(srcs[0])}" '
                     f'alt="turntable, drag to turn" draggable="false"><p>drag to turn · <span class="frame">1</span>'
                     f' / {len(srcs)}</p></div>')
    if a["settings"] or a["timings"]:
        parts.append("<details><summary>settings and times</summary><pre>"
                     + e(json.dumps({"settings": a["settings"], "timings": a["timings"]}, indent=1)) + "</pre></details>")
    parts.append("</section>")
    return "".join(parts)


_CSS = """
body{font:14px/1.4 system-ui,sans-serif;margin:0 1.5em 3em;color:#222;background:#fafafa}
header{position:sticky;top:0;background:#fafafa;padding:.5em 0;border-bottom:1px solid #ddd;z-index:1}
h1{font-size:1.4em;margin:.2em 0}h2{font-size:1.15em;margin:.2em 0}
#filter{width:20em;padding:.3em}
table{border-collapse:collapse;margin:1em 0;background:#fff}
th,td{border:1px solid #ddd;padding:.25em .6em;text-align:left}
th[data-k]{cursor:pointer;user-select:none}th[data-k]:hover{background:#eef}
tr.st-failed td,section.st-failed{background:#fdecea}
.err{color:#b00020}.missing{color:#8a5a00}.warn{color:#8a5a00;margin:.2em 0}
section.asset{background:#fff;border:1px solid #ddd;border-radius:6px;padding:.6em 1em;margin:1em 0}
.status{font-weight:normal;color:#666;font-size:.85em}
.maps{display:flex;flex-wrap:wrap;gap:.6em}
figure{margin:0;text-align:center;font-size:.85em}figure img{display:block;image-rendering:auto;
background:repeating-conic-gradient(#ddd 0 25%,#fff 0 50%) 50%/16px 16px}
.turntable img{cursor:ew-resize;max-width:100%;touch-action:none}
pre{font-size:12px;max-height:20em;overflow:auto;background:#f4f4f4;padding:.5em}
.hidden{display:none}
"""

_JS = r"""
(function () {
  var table = document.getElementById('assets');
  var tbody = table.tBodies[0];
  var state = {k: -1, desc: false};
  Array.prototype.forEach.call(table.tHead.rows[0].cells, function (th) {
    if (!th.hasAttribute('data-k')) return;
    th.addEventListener('click', function () {
      var k = +th.getAttribute('data-k');
      state.desc = state.k === k ? !state.desc : th.hasAttribute('data-desc');
      state.k = k;
      var rows = Array.prototype.slice.call(tbody.rows);
      rows.sort(function (a, b) {
        var x = a.cells[k].getAttribute('data-v'), y = b.cells[k].getAttribute('data-v');
        var nx = parseFloat(x), ny = parseFloat(y);
        var c = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : (x < y ? -1 : x > y ? 1 : 0);
        return state.desc ? -c : c;
      });
      rows.forEach(function (r) { tbody.appendChild(r); });
    });
  });
  var filter = document.getElementById('filter');
  filter.addEventListener('input', function () {
    var q = filter.value.trim().toLowerCase();
    document.querySelectorAll('[data-name]').forEach(function (el) {
      el.classList.toggle('hidden', q !== '' && el.getAttribute('data-name').indexOf(q) < 0);
    });
  });
  document.querySelectorAll('.turntable').forEach(function (box) {
    var frames = JSON.parse(box.getAttribute('data-frames'));
    var img = box.querySelector('img'), label = box.querySelector('.frame');
    var i = 0, x0 = null, i0 = 0;
    function show(k) {
      i = ((k % frames.length) + frames.length) % frames.length;
      img.src = frames[i];
      label.textContent = String(i + 1);
    }
    img.addEventListener('pointerdown', function (ev) {
      x0 = ev.clientX; i0 = i;
      if (img.setPointerCapture) img.setPointerCapture(ev.pointerId);
      ev.preventDefault();
    });
    img.addEventListener('pointermove', function (ev) {
      if (x0 === null) return;
      show(i0 + Math.round((ev.clientX - x0) / 8));
    });
    function stop() { x0 = null; }
    img.addEventListener('pointerup', stop);
    img.addEventListener('pointercancel', stop);
  });
})();
"""
