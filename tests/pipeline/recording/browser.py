"""A real headless browser (Debian's chromium driven by playwright) looking at a served web viewer."""
from __future__ import annotations

import io
import shutil
import time

import numpy as np
from matplotlib.image import imread

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
#: Software WebGL (SwiftShader) and nothing that reaches out to the network.
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]


class BrowserUnavailable(Exception):
    """No headless browser can run here: the message says why."""


def _launch(p):
    if not shutil.which(CHROMIUM):
        raise BrowserUnavailable("no chromium: apt-get install -y chromium (`make browser`)")
    try:
        return p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
    except Exception as error:  # the browser exists but cannot start here
        raise BrowserUnavailable(f"chromium cannot start: {str(error).splitlines()[0]}") from None


def screenshot_when(url: str, drawn, *, timeout: float = 120.0, size=(1280, 800)) -> tuple[np.ndarray, float]:
    """Open ``url`` and take screenshots until ``drawn(rgb)`` holds (the data has loaded and is drawn).

    Returns the last screenshot (RGB in 0-255) and the seconds it took; on timeout the last one.
    Raises :class:`BrowserUnavailable` when no browser can run here.
    """
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise BrowserUnavailable("playwright is not installed (pip install -r requirements.lock)") from None
    start = time.monotonic()
    with sync_playwright() as p:
        browser = _launch(p)
        try:
            page = browser.new_page(viewport={"width": size[0], "height": size[1]})
            page.goto(url)
            while True:
                rgb = np.rint(imread(io.BytesIO(page.screenshot(timeout=timeout * 1000)))[..., :3] * 255)
                if drawn(rgb) or time.monotonic() - start > timeout:
                    return rgb, time.monotonic() - start
                time.sleep(0.5)
        finally:
            browser.close()
