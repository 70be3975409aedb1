"""Headless Chromium for the viewer's tests and benchmark (playwright driving Debian's chromium).

Playwright's own browser download does not work on machines without a general
network, so the system Chromium is used (`apt-get install chromium`; .ci/run
installs it when /usr/bin/chromium is missing). The flags are the ones that
work in a root sandbox with no network: no sandbox, no GPU (WebGL falls back
to SwiftShader), no background networking, a fresh profile.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

CHROMIUM_FLAGS: tuple[str, ...] = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",  # software WebGL without a GPU (plotly's 3D scene)
)


def chromium_path() -> str | None:
    """The system Chromium's executable, or None."""
    for name in ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def why_no_browser() -> str | None:
    """None if the browser tests can run, else the reason they cannot."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install 'flock-opt[dev]')"
    if chromium_path() is None:
        return "no Chromium on this machine (as root: apt-get install -y chromium)"
    return None


@contextmanager
def chromium(width: int = 1400, height: int = 900) -> Iterator[Any]:
    """A playwright BrowserContext of headless system Chromium with a fresh profile."""
    from playwright.sync_api import sync_playwright

    profile = tempfile.mkdtemp(prefix="flock-chromium-")
    try:
        with sync_playwright() as pw:
            context = pw.chromium.launch_persistent_context(
                profile,
                executable_path=chromium_path(),
                headless=True,
                args=list(CHROMIUM_FLAGS),
                viewport={"width": width, "height": height},
            )
            try:
                yield context
            finally:
                context.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def open_viewer(context: Any, page_path: str | os.PathLike[str], timeout_s: float = 120.0) -> Any:
    """Open a viewer page from file:// and wait until it has drawn.

    Returns:
        (page, errors, seconds): the playwright Page, the list of console errors
        and uncaught exceptions seen so far (it keeps growing while the page is
        used), and the page's own time from navigation start to its first
        complete drawing (`flockViewer.timing.ready_ms`) in s.
    """
    page = context.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(f"uncaught: {e}"))
    url = Path(page_path).resolve().as_uri()
    start = time.perf_counter()
    page.goto(url, timeout=timeout_s * 1000)
    page.wait_for_function(
        "window.flockViewer && (window.flockViewer.ready || "
        "document.getElementById('error').textContent.length > 0)",
        timeout=timeout_s * 1000,
    )
    ready = page.evaluate("window.flockViewer.ready ? window.flockViewer.timing.ready_ms : null")
    if ready is None:
        errors.append(page.inner_text("#error"))
    seconds = (ready / 1000.0) if ready is not None else time.perf_counter() - start
    return page, errors, seconds


def move_slider(page: Any, index: int) -> None:
    """Move the time slider to recorded frame `index` as a user would, and wait for the drawing."""
    page.eval_on_selector(
        "#slider",
        "(el, v) => { el.value = String(v); el.dispatchEvent(new Event('input')); }",
        index,
    )
    page.wait_for_function(f"window.flockViewer.frame === {int(index)}")


def drawn_positions(page: Any) -> list[list[float]]:
    """The (x, y, z) lists of the agents' 3D markers as plotly holds them."""
    return page.evaluate(
        "(() => { const d = document.getElementById('view3d').data[0];"
        " return [Array.from(d.x), Array.from(d.y), Array.from(d.z)]; })()"
    )
