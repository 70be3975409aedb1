"""The viewer page in a real browser (headless Chromium): it draws, the slider moves the agents.

Skipped, with the reason, only where playwright or Chromium is missing; under CI
(CI=true) a missing browser is an error, because .ci/run installs it.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from flock_env.params import MetricParams
from flock_env.record import record_episode
from flock_env.viewer import write_page
from tests.browser import chromium, drawn_positions, move_slider, open_viewer, why_no_browser

REASON = why_no_browser()
if REASON is not None and os.environ.get("CI") == "true":
    pytest.fail(f"CI must run the browser test, but: {REASON}", pytrace=False)
pytestmark = pytest.mark.skipif(REASON is not None, reason=str(REASON))


@pytest.fixture(scope="module")
def viewer(tmp_path_factory):
    """(recording, page, console errors) of a 60-agent metric flock that collides, 2 s,
    opened once in headless Chromium for the tests of this module."""
    p = MetricParams(n_agents=60, n_samples=20)
    rec = record_episode(p, (1.0, 0.1, 0.05), [5], n_max=5, env_id="Flock-Metric-v0")
    path = write_page(rec, tmp_path_factory.mktemp("viewer") / "colliding.html")
    with chromium() as context:
        page, errors, _ = open_viewer(context, path)
        yield rec, page, errors


def _recorded(rec, i):
    X = rec.X[i, 0]
    return X - X.mean(axis=0)


def test_slider_moves_the_agents_to_the_recorded_positions(viewer) -> None:
    rec, page, errors = viewer
    drawn = {}
    for i in (3, 15):
        move_slider(page, i)
        xyz = np.array(drawn_positions(page)).T  # (N, 3)
        np.testing.assert_allclose(xyz, _recorded(rec, i), atol=1e-4)
        drawn[i] = xyz
        assert page.inner_text("#time").startswith(f"t = {rec.times[i]:.2f} s")
    assert np.abs(drawn[3] - drawn[15]).max() > 0.1  # the agents moved
    assert errors == []


def test_page_has_no_errors_and_the_screenshot_is_not_blank(viewer, tmp_path) -> None:
    from PIL import Image

    rec, page, errors = viewer
    first = next(e for e in rec.events)
    i = int(np.searchsorted(rec.frame, first.frame))  # first recorded frame at or after it
    move_slider(page, i)
    circled = page.evaluate("document.getElementById('view3d').data[2].x.length")
    assert circled == len(first.agents)  # the agents of the collision are highlighted
    page.click("#play")
    page.wait_for_function(f"window.flockViewer.frame > {i}")  # play advances the time
    page.click("#play")
    box = "document.getElementById('view3d').layout.scene.xaxis.range[1]"
    whole = page.evaluate(box)
    page.check("#zoom")  # the box shrinks to the collapsed flock
    page.wait_for_function(f"{box} < {whole}")
    page.select_option("#colour", "speed")
    page.select_option("#rank", "3")
    shot = tmp_path / "viewer.png"
    page.screenshot(path=str(shot))
    assert errors == []
    box = page.locator("#view3d").bounding_box()
    image = Image.open(shot).convert("RGB")
    scene = image.crop((box["x"], box["y"], box["x"] + box["width"], box["y"] + box["height"]))
    for name, img in (("page", image), ("3D view", scene)):
        pixels = np.asarray(img).reshape(-1, 3)
        colours, counts = np.unique(pixels, axis=0, return_counts=True)
        assert len(colours) > 50, f"the {name} has only {len(colours)} colours"
        assert counts.max() / counts.sum() < 0.95, f"the {name} is one colour"
    # The drawn agents and arrows are coloured; grid, text and background are grey.
    rgb = np.asarray(scene).reshape(-1, 3).astype(int)
    coloured = (rgb.max(axis=1) - rgb.min(axis=1)) > 60
    assert coloured.mean() > 0.002, f"only {coloured.sum()} coloured pixels in the 3D view"
