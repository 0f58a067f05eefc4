#!/usr/bin/env python3
"""The review page of a 100-asset batch: how long `bakery report` takes to write it, how large it
is, and how long headless Chromium takes to open it from the disk (to its load event, and until
every image in view has loaded). The assets are copies of one bake at 1024^2 (normal, height,
AO, curvature; the compare sheet), with a batch summary naming them. Prints the manual's table (docs/).

Run by hand: python samples/bench_review.py [--assets 100]   (needs chromium and playwright)
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--assets", type=int, default=100)
    ap.add_argument("--res", type=int, default=1024)
    args = ap.parse_args()
    from bakery.scenes import write_plane_scene

    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "src")
        os.makedirs(src)
        write_plane_scene(src, 48)
        one = os.path.join(tmp, "one")
        subprocess.run([sys.executable, "-m", "cli", "bake", os.path.join(src, "high.ply"), "--low",
                        os.path.join(src, "low.obj"), "-o", one, "--res", str(args.res), "--maps",
                        "normal,height,ao,curvature", "--preview", "-q"], check=True)
        rows = []
        for i in range(args.assets):
            out = os.path.join(tmp, "out", f"asset{i:03d}")
            shutil.copytree(one, out, ignore=shutil.ignore_patterns("review*"))
            rows.append({"name": f"asset{i:03d}", "status": "failed" if i % 17 == 5 else "baked",
                         "seconds": 1.0 + i % 7, "warnings": [], "error": "a made-up failure" if i % 17 == 5 else None,
                         "out": out})
        summary = os.path.join(tmp, "assets.batch.json")
        with open(summary, "w") as fh:
            json.dump({"assets": rows}, fh)
        page = os.path.join(tmp, "assets.review.html")
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "cli", "report", summary, "-o", page, "-q"], check=True)
        t_write = time.perf_counter() - t0
        files = os.path.join(tmp, "assets.review_files")
        size = os.path.getsize(page) + sum(os.path.getsize(os.path.join(files, f)) for f in os.listdir(files))
        from playwright.sync_api import sync_playwright

        exe = shutil.which("chromium") or shutil.which("chromium-browser")
        loads, visible = [], []
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=exe, args=["--no-sandbox"])
            for _ in range(3):
                ctx = browser.new_context(viewport={"width": 1400, "height": 900})
                p = ctx.new_page()
                t0 = time.perf_counter()
                p.goto("file://" + page, wait_until="load")
                loads.append(time.perf_counter() - t0)
                p.wait_for_function("Array.from(document.images).filter(i => i.getBoundingClientRect().top < "
                                    "innerHeight).every(i => i.complete && i.naturalWidth > 0)")
                visible.append(time.perf_counter() - t0)
                ctx.close()
            browser.close()
        print(f"## Review page of a {args.assets}-asset batch ({args.res}^2 maps; Chromium, best of 3)\n")
        print("| write s | page + thumbnails MiB | open to load event s | to every image in view s |")
        print("|---|---|---|---|")
        print(f"| {t_write:.1f} | {size / 2**20:.1f} | {min(loads):.2f} | {min(visible):.2f} |\n")


if __name__ == "__main__":
    main()
