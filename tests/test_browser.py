"""A real run's index.html in headless Chromium (Debian's chromium and chromium-driver,
driven by Selenium): no console error, every image loaded, the video playable with the
run's duration, a screenshot saved."""

import shutil
from pathlib import Path

import pytest

from cddr_mj.cli.run import main


@pytest.fixture(scope="module")
def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    exe, drv = shutil.which("chromium"), shutil.which("chromedriver")
    from conftest import needs

    needs("browser", bool(exe and drv), "install Debian's chromium and chromium-driver (./dev test does)")
    opts = webdriver.ChromeOptions()
    opts.binary_location = exe
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1280,2000",
              "--autoplay-policy=no-user-gesture-required"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(options=opts, service=Service(drv))
    yield d
    d.quit()


def test_index_html_of_a_real_run(tmp_path, browser, requires_gl):
    assert main(["square", "--duration", "4", "--fps", "10", "--size", "320x240", "--quiet", "--out", str(tmp_path)]) == 0
    (d,) = tmp_path.iterdir()
    index = d / "index.html"
    text = index.read_text()
    assert "http://" not in text and "https://" not in text and "<script" not in text  # self-contained
    browser.get(index.as_uri())
    browser.execute_async_script("""
        const done = arguments[arguments.length - 1];
        const v = document.querySelector('video');
        const imgs = [...document.images];
        const ready = () => imgs.every(i => i.complete) && v.readyState >= 1;
        const t0 = Date.now();
        (function wait() { if (ready() || Date.now() - t0 > 20000) done(); else setTimeout(wait, 100); })();
    """)
    widths = browser.execute_script("return [...document.images].map(i => [i.getAttribute('src'), i.naturalWidth]);")
    assert len(widths) >= 10
    assert all(w > 0 for _, w in widths), [s for s, w in widths if not w]
    duration = browser.execute_script("return document.querySelector('video').duration;")
    assert duration == pytest.approx(4.0, abs=1.5 / 10), duration  # 41 frames at 10 fps: the run's 4 s, one frame
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert errors == []
    shot = Path(tmp_path / "index.png")
    browser.save_screenshot(str(shot))
    assert shot.stat().st_size > 10_000
    from PIL import Image

    with Image.open(shot) as im:
        assert im.size[0] >= 1000
