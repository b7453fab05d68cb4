"""The 3-D viewer in a real browser: Debian's Chromium, headless, driven by Selenium.

The page is opened from disk with the network off (no proxy reachable, background
networking disabled); every resource it loads must be ``file:`` or ``data:``. Screenshots
are read back with Pillow: the scene and both charts are drawn (not blank), and moving
the slider moves the legs (the scene changes) while the charts stay drawn.
"""

from __future__ import annotations

import io
import re
import time

import numpy as np
import pytest
from conftest import EXAMPLES, need

from firmware_export.cli.main import main

TRIPOD = EXAMPLES / "gaits" / "tripod.yaml"
LIBRARY = EXAMPLES / "library" / "moves.yaml"


@pytest.fixture(scope="module")
def browser():
    chromium, driver = need("chromium"), need("chromedriver")
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--window-size=1400,1000",
                 "--proxy-server=127.0.0.1:9", "--use-gl=angle", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader"):
        opts.add_argument(flag)
    d = webdriver.Chrome(service=Service(driver), options=opts)
    yield d
    d.quit()


def page_data(html: bytes) -> dict:
    """The page's embedded data (its JSON script element)."""
    import json

    text = html.decode()
    m = re.search(r'<script type="application/json" id="view-data">(.*?)</script>', text, re.S)
    assert m is not None
    return json.loads(m.group(1))


def open_page(browser, path):
    browser.get(path.resolve().as_uri())
    for _ in range(300):
        if browser.execute_script("return !!(window.viewer && window.viewer.ready) || "
                                  "(window.viewerErrors || []).length > 0"):
            break
        time.sleep(0.1)
    assert browser.execute_script("return window.viewerErrors") == []
    assert browser.execute_script("return window.viewer.ready") is True


def shot(browser, element_id):
    from PIL import Image

    png = browser.find_element("id", element_id).screenshot_as_png
    return np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)


def drawn(img):
    """Not blank: a real share of the pixels differ from the background."""
    background = np.median(img)
    return np.mean(np.abs(img - background) > 30) > 0.01


@pytest.fixture(scope="module")
def tripod_page(tmp_path_factory):
    out = tmp_path_factory.mktemp("view") / "tripod"
    assert main(["view", str(TRIPOD), "-o", str(out)]) == 0
    return out / "view.html"


def test_page_has_no_remote_sources_and_is_a_few_mb(tripod_page):
    html = tripod_page.read_text()
    assert not re.search(r"<script[^>]+src=", html, re.I)
    assert not re.search(r"<link[^>]+href=", html, re.I)
    assert not re.search(r"url\(\s*['\"]?https?://|@import", html, re.I)
    assert tripod_page.stat().st_size < 4_000_000


def test_tripod_view_draws_and_the_slider_moves_the_legs(browser, tripod_page):
    open_page(browser, tripod_page)
    resources = browser.execute_script(
        "return performance.getEntriesByType('resource').map(function (e) { return e.name; })")
    assert all(r.startswith(("file:", "data:", "blob:")) for r in resources), resources
    scene0 = shot(browser, "scene")
    charts0 = [shot(browser, "angles"), shot(browser, "speeds")]
    assert drawn(scene0) and all(drawn(c) for c in charts0)
    browser.execute_script("var s = document.getElementById('frame'); s.value = 120; "
                           "s.dispatchEvent(new Event('input'));")
    time.sleep(1.0)
    assert browser.execute_script("return window.viewer.frame()") == 120
    scene1 = shot(browser, "scene")
    charts1 = [shot(browser, "angles"), shot(browser, "speeds")]
    moved = np.abs(scene1 - scene0) > 30
    assert moved.mean() > 0.001, "the robot did not move"
    assert drawn(scene1) and all(drawn(c) for c in charts1)
    figures = browser.find_element("id", "figures").text
    assert "time 2.40 s" in figures and "frame 120" in figures and "feet down" in figures
    assert browser.execute_script("return window.viewerErrors") == []


def test_play_advances_frames(browser, tripod_page):
    open_page(browser, tripod_page)
    browser.find_element("id", "play").click()
    deadline = time.monotonic() + 30.0  # a loaded machine draws slowly: wait for frames
    while browser.execute_script("return window.viewer.frame()") <= 10:
        assert time.monotonic() < deadline, "play did not advance past frame 10 in 30 s"
        time.sleep(0.1)
    browser.find_element("id", "play").click()
    stopped = browser.execute_script("return window.viewer.frame()")
    time.sleep(0.5)
    assert browser.execute_script("return window.viewer.frame()") == stopped  # paused
    assert browser.execute_script("return window.viewerErrors") == []


def test_library_view_selects_moves_and_transitions(browser, tmp_path):
    out = tmp_path / "lib"
    assert main(["view", str(LIBRARY), "-o", str(out)]) == 0
    page = out / "view.html"
    open_page(browser, page)
    names = browser.execute_script(
        "return Array.from(document.getElementById('clip').options).map(o => o.text)")
    assert names[0] == "sequence tour" and "forward->turn_left" in names
    assert "loop:wave_forward" in names and "sit_down" in names
    index = names.index("forward->turn_left")
    browser.execute_script(f"var s = document.getElementById('clip'); s.value = {index}; "
                           "s.dispatchEvent(new Event('change'));")
    time.sleep(1.5)
    assert "segment forward->turn_left" in browser.find_element("id", "figures").text
    assert drawn(shot(browser, "scene"))
    assert browser.execute_script("return window.viewerErrors") == []


def _watching(tmp_path):
    """``view --watch`` of a copy of the tripod, once it watches: (source, spec, page, proc)."""
    import subprocess
    import sys

    source = TRIPOD.read_text().replace("../robots/", str(EXAMPLES / "robots") + "/")
    spec, page = tmp_path / "tripod.yaml", tmp_path / "out" / "view.html"
    spec.write_text(source)
    proc = subprocess.Popen([sys.executable, "-m", "firmware_export.cli.main", "view", str(spec),
                             "-o", str(page.parent), "--watch"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stderr is not None
    for line in proc.stdout:
        if line.startswith("watching"):
            break
    return source, spec, page, proc


@pytest.mark.slow
def test_watch_rewrites_the_page_on_a_saved_change_and_survives_a_bad_edit(tmp_path):

    source, spec, page, proc = _watching(tmp_path)
    try:
        first = page.read_bytes()

        def wait_change(old: bytes) -> bytes:
            for _ in range(600):
                time.sleep(0.05)
                new = page.read_bytes()
                if new != old:
                    return new
            raise AssertionError("the page was not rewritten")

        spec.write_text(source.replace("step_height_mm: 30.0", "step_height_mm: 40.0"))
        second = wait_change(first)
        # the new page holds the higher swing: its highest foot is 10 mm higher
        top = [np.asarray(page_data(p)["clips"][0]["legs"])[:, :, 3, 2].max()
               for p in (first, second)]
        assert abs((top[1] - top[0]) - 10.0) < 0.2
        spec.write_text(source.replace("step_height_mm: 30.0", "step_height_mm: true"))
        line = proc.stderr.readline()
        assert "swing.step_height_mm" in line and "expected a number" in line
        assert proc.poll() is None and page.read_bytes() == second
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.mark.slow
def test_watch_survives_any_replacement_of_the_watched_file(tmp_path):
    """A FIFO, a device-sized file or a huge file in place of the spec: one error line each,
    memory stays small (the file is stat'ed, and read only within the YAML bound), and the
    next good save is planned."""
    import os

    source, spec, page, proc = _watching(tmp_path)
    try:
        first = page.read_bytes()
        spec.unlink()
        os.mkfifo(spec)
        line = proc.stderr.readline()
        assert "FIFO" in line and proc.poll() is None
        spec.unlink()
        with open(spec, "wb") as fh:           # 300 MB, sparse: cheap on disk
            fh.truncate(300 << 20)
        line = proc.stderr.readline()
        assert "file too large" in line and proc.poll() is None
        with open(f"/proc/{proc.pid}/status") as fh:
            peak_kb = next(int(v.split()[1]) for v in fh if v.startswith("VmHWM"))
        assert peak_kb < 200 * 1024, f"{peak_kb} kB"
        fresh = tmp_path / "fresh.yaml"
        fresh.write_text(source.replace("step_height_mm: 30.0", "step_height_mm: 35.0"))
        os.replace(fresh, spec)
        for _ in range(600):
            time.sleep(0.05)
            if page.read_bytes() != first:
                break
        else:
            raise AssertionError("the page was not rewritten after a good save")
        assert proc.poll() is None
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_a_watched_page_reloads_itself_and_keeps_its_clip_frame_and_camera(browser, tmp_path):
    """``view --watch`` of the library: after a one-move edit the open page reloads on its
    own (its stamp becomes the new page's) with the same clip, frame and camera."""
    import subprocess
    import sys

    lib = tmp_path / "moves.yaml"
    source = LIBRARY.read_text().replace("../robots/", str(EXAMPLES / "robots") + "/").replace(
        "../envelopes/", f"{EXAMPLES / 'envelopes'}/")
    lib.write_text(source)
    page = tmp_path / "out" / "view.html"
    proc = subprocess.Popen([sys.executable, "-m", "firmware_export.cli.main", "view", str(lib),
                             "-o", str(page.parent), "--watch"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stdout:
            if line.startswith("watching"):
                break
        open_page(browser, page)
        first = browser.execute_script("return window.viewer.stamp")
        assert first and f'"{first}"' in (page.parent / "view.stamp.js").read_text()
        names = browser.execute_script(
            "return Array.from(document.getElementById('clip').options).map(o => o.text)")
        index = names.index("loop:turn_left")
        browser.execute_script(f"var s = document.getElementById('clip'); s.value = {index}; "
                               "s.dispatchEvent(new Event('change'));")
        time.sleep(1.0)
        browser.execute_script("window.viewer.show(17); return Plotly.relayout("
                               "document.getElementById('scene'), {'scene.camera': "
                               "{eye: {x: 0.3, y: -2.0, z: 0.5}}})")
        time.sleep(0.5)
        lib.write_text(source.replace("cycle: {time_s: 1.6}", "cycle: {time_s: 1.7}"))
        for _ in range(600):
            time.sleep(0.1)
            stamp = browser.execute_script("return window.viewer && window.viewer.ready && "
                                           "window.viewer.stamp")
            if stamp and stamp != first:
                break
        else:
            raise AssertionError("the page did not reload itself")
        assert f'"{stamp}"' in (page.parent / "view.stamp.js").read_text()
        assert browser.execute_script("return window.viewer.clip()") == "loop:turn_left"
        assert browser.execute_script("return window.viewer.frame()") == 17
        eye = browser.execute_script("return window.viewer.camera().eye")
        assert abs(eye["x"] - 0.3) < 1e-6 and abs(eye["y"] + 2.0) < 1e-6
        assert abs(eye["z"] - 0.5) < 1e-6
        assert browser.execute_script("return window.viewerErrors") == []
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_a_page_written_once_is_not_live(tripod_page):
    html = tripod_page.read_text()
    assert '<script type="application/json" id="live-stamp">null</script>' in html
    assert not (tripod_page.parent / "view.stamp.js").exists()
