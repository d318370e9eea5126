"""Playwright driving Debian's chromium (no browser download): one launcher for the browser tests.

The arguments keep a headless Chromium from reaching the network (no component updates, no
sync, no background requests), so a test that passes did so without anything outside the page.
"""

from __future__ import annotations

import contextlib

from _report_cdp import CHROMIUM

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


@contextlib.contextmanager
def chromium_page(parts, width: int = 1400, height: int = 900):
    """A fresh page in a fresh browser; yields ``(page, errors)``, errors being the console
    errors and uncaught exceptions seen so far. Skips (or fails under ``--require=browser``)
    when the playwright package is missing."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        parts.missing("browser", "the playwright Python package is not installed (pip install playwright)")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            errors: list[str] = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            yield page, errors
        finally:
            browser.close()
