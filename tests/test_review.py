"""The review page (`bakery report`, and the page every `bake --preview` and `batch` writes),
checked in headless Chromium (Debian's chromium driven by Playwright): no console errors, every
image loads, sorting by error puts the worst asset first, dragging the turntable turns it; and
the report of incomplete folders names what is missing instead of failing."""

import json
import os
import shutil
import subprocess
import sys

import pytest
from click.testing import CliRunner

from cli.main import cli


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _bakery(*args):
    return subprocess.run([sys.executable, "-m", "cli", *map(str, args)], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """A 3-asset batch with previews (one asset fails: its high is missing), and turntable frames
    beside one bake."""
    from bakery.scenes import write_plane_scene

    root = tmp_path_factory.mktemp("review")
    for name, n in (("flat", 8), ("bumpy", 24)):
        (root / name).mkdir()
        write_plane_scene(root / name, n)
    manifest = root / "assets.toml"
    manifest.write_text('[defaults]\nres = 64\nmaps = "normal,height,ao"\npreview = true\nao_rays = 4\n\n'
                        '[[asset]]\nname = "flat"\nhigh = "flat/high.ply"\nlow = "flat/low.obj"\n\n'
                        '[[asset]]\nname = "bumpy"\nhigh = "bumpy/high.ply"\nlow = "bumpy/low.obj"\n\n'
                        '[[asset]]\nname = "lost"\nhigh = "lost/high.ply"\nlow = "flat/low.obj"\n')
    r = _bakery("batch", manifest, "-q")
    assert r.returncode == 1, r.stderr  # "lost" fails
    r = _bakery("preview", root / "out" / "bumpy" / "low.obj" if (root / "out" / "bumpy" / "low.obj").exists()
                else root / "bumpy" / "low.obj", "--normal", root / "out" / "bumpy" / "normal.png", "-o",
                root / "out" / "bumpy" / "turn.png", "--turntable", "8", "--size", "96x72", "-q")
    assert r.returncode == 0, r.stderr
    r = _bakery("report", root / "assets.batch.json", "-o", root / "page.html", "-q")
    assert r.returncode == 0, r.stderr
    return root


def test_batch_and_bake_write_their_pages(batch):
    assert (batch / "assets.review.html").is_file() and (batch / "assets.review_files").is_dir()
    bake = batch / "out" / "flat"
    rep = json.loads((bake / "report.json").read_text())
    assert rep["outputs"]["review"] == "review.html" and (bake / "review.html").is_file()
    assert (bake / "review_files").is_dir()


def test_the_page_in_chromium(batch, tmp_path):
    exe = _chromium()
    if exe is None:
        pytest.skip("no Chromium here (.ci/run installs Debian's chromium)")
    sync_api = pytest.importorskip("playwright.sync_api")
    page_url = (batch / "page.html").as_uri()
    errors = []
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1200, "height": 900})
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_url)
        page.wait_for_load_state("load")
        # failed assets first, with their one-line error
        first = page.locator("#assets tbody tr").first
        assert "lost" in first.inner_text() and "failed" in first.inner_text()
        # every image loads (scrolled to, as the lazy ones load when seen)
        imgs = page.locator("img")
        assert imgs.count() >= 8
        for i in range(imgs.count()):
            imgs.nth(i).scroll_into_view_if_needed()
        page.wait_for_function("Array.from(document.images).every(i => i.complete)")
        sizes = page.evaluate("Array.from(document.images).map(i => [i.getAttribute('src'), i.naturalWidth])")
        assert all(w > 0 for _, w in sizes), [s for s, w in sizes if not w]
        # sorting by error: the worst asset first
        page.locator("th", has_text="error mean").click()
        values = page.evaluate("Array.from(document.querySelectorAll('#assets tbody tr')).map("
                               "r => [r.cells[0].innerText, parseFloat(r.cells[2].getAttribute('data-v'))])")
        assert values[0][1] == max(v for _, v in values) and values[0][1] > 0, values
        # the filter box
        page.fill("#filter", "bump")
        shown = page.evaluate("Array.from(document.querySelectorAll('#assets tbody tr')).filter("
                              "r => !r.classList.contains('hidden')).map(r => r.cells[0].innerText)")
        assert shown == ["bumpy"]
        page.fill("#filter", "")
        # the turntable turns when dragged
        tt = page.locator(".turntable img")
        tt.scroll_into_view_if_needed()
        before = tt.get_attribute("src")
        box = tt.bounding_box()
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        page.mouse.down()
        page.mouse.move(box["x"] + box["width"] / 2 + 30, box["y"] + box["height"] / 2, steps=5)
        page.mouse.up()
        assert tt.get_attribute("src") != before
        assert page.locator(".turntable .frame").inner_text() != "1"
        page.evaluate("window.scrollTo(0, 0)")
        page.screenshot(path=str(tmp_path / "review.png"), full_page=True)
        browser.close()
    assert not errors, errors
    assert (tmp_path / "review.png").stat().st_size > 10_000


def test_report_names_what_is_missing_and_never_fails(batch, tmp_path):
    """Folders of older bakes or with files gone: the page shows what is there."""
    old = tmp_path / "old"
    shutil.copytree(batch / "out" / "flat", old / "flat")
    shutil.copytree(batch / "out" / "bumpy", old / "bumpy")
    os.unlink(old / "flat" / "height.exr")
    rep = json.loads((old / "bumpy" / "report.json").read_text())
    for key in ("outputs", "preview", "counts", "bakery"):  # as an older version wrote it
        rep.pop(key, None)
    (old / "bumpy" / "report.json").write_text(json.dumps(rep))
    (old / "broken").mkdir()
    (old / "broken" / "report.json").write_text("{not json")
    r = CliRunner().invoke(cli, ["report", str(old), str(tmp_path / "nowhere"), "-o", str(tmp_path / "r.html")])
    assert r.exit_code == 0, r.output
    page = (tmp_path / "r.html").read_text()
    assert "missing: height.exr" in page and "report.json (unreadable)" in page
    assert "normal" in page and "nowhere" in r.output
