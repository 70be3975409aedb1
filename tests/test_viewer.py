"""flock_env.viewer without a browser: a self-contained page that holds the recording."""

from __future__ import annotations

import base64
import gzip
import json
import re

import numpy as np
import pytest

from flock_env.params import MetricParams
from flock_env.record import Event, Recording, record_episode
from flock_env.viewer import page_html, write_page


def _meta_and_data(page: str) -> tuple[dict, np.ndarray]:
    meta = json.loads(re.search(r'<script id="meta" type="application/json">(.*?)</script>',
                                page, re.S).group(1))  # fmt: skip
    blob = re.search(r'<script id="data" type="text/plain">(.*?)</script>', page, re.S).group(1)
    return meta, np.frombuffer(gzip.decompress(base64.b64decode(blob)), dtype="<f4")


def _array(meta: dict, data: np.ndarray, b: int, name: str) -> np.ndarray:
    off, n = meta["index"][meta["flocks"][b]["arrays"][name]]
    return data[off : off + n]


def test_page_is_self_contained_and_holds_the_recording(tmp_path) -> None:
    p = MetricParams(n_agents=30, n_samples=5)
    rec = record_episode(p, (0.19, 0.895, 1.0), [3, 4], n_max=4, env_id="Flock-Metric-v0")
    page = page_html(rec)
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=", page)  # nothing fetched
    meta, data = _meta_and_data(page)
    assert meta["frames"] == rec.frame.tolist() and meta["n_flocks"] == 2
    assert meta["drawn"] == list(range(30))
    for b in range(2):
        Y = _array(meta, data, b, "Y").reshape(len(rec.frame), 30, 3)
        com = rec.X[:, b].mean(axis=1, keepdims=True)
        np.testing.assert_allclose(Y, rec.X[:, b] - com, atol=1e-4)
        gamma = np.array(meta["flocks"][b]["gamma"], dtype=float)
        np.testing.assert_allclose(gamma, rec.gamma[:, b].T, atol=1e-6)
        assert meta["flocks"][b]["seed"] == str([3, 4][b])
    path = write_page(rec, tmp_path / "v.html")
    assert path.read_text(encoding="utf-8") == page


def test_paper_size_episode_page_is_under_5_mb(tmp_path) -> None:
    rec = record_episode(MetricParams(), (0.19, 0.895, 1.0), [0])  # 100 agents, 8 s
    rec.save(tmp_path / "e.npz")
    page = write_page(tmp_path / "e.npz")
    assert page == tmp_path / "e.html"
    assert page.stat().st_size < 5e6


def _synthetic(n_agents: int, frames: int, events: tuple[Event, ...]) -> Recording:
    p = MetricParams(n_agents=n_agents, n_samples=frames - 1)
    rng = np.random.default_rng(0)
    X = rng.normal(size=(frames, 1, n_agents, 3)) * 5
    V = rng.normal(size=(frames, 1, n_agents, 3)) * 0.05 + np.array([0.05, 0, 0])
    return Recording(
        params=p, frame=np.arange(frames) * p.sample_every, X=X, V=V,
        J=np.ones((frames - 1, 1, 3)), r0=None, gamma=rng.random((frames - 1, 1, 3)),
        events=events, seeds=(None,),
    )  # fmt: skip


def test_large_flocks_are_subsampled_by_the_stated_rule() -> None:
    events = (Event(0, 0, 20, (1, 2)), Event(0, 0, 40, (5, 2999)))
    rec = _synthetic(3000, 3, events)
    meta, data = _meta_and_data(page_html(rec, max_agents=1000))
    # every 3rd agent (k = ceil(3000 / 1000)) plus those in events
    assert meta["drawn"] == sorted(set(range(0, 3000, 3)) | {1, 2, 5, 2999})
    assert meta["subsample"] == 3
    Y = _array(meta, data, 0, "Y").reshape(3, len(meta["drawn"]), 3)
    com = rec.X[:, 0].mean(axis=1, keepdims=True)
    np.testing.assert_allclose(Y, (rec.X[:, 0] - com)[:, meta["drawn"]], atol=1e-4)


def test_bad_arguments_are_named() -> None:
    rec = _synthetic(10, 2, ())
    with pytest.raises(ValueError, match="rank must be <= N - 1 = 9"):
        page_html(rec, rank=10)
    with pytest.raises(ValueError, match="max_agents"):
        page_html(rec, max_agents=0)
    with pytest.raises(ValueError, match="out is required"):
        write_page(rec)


def test_plotly_js_is_the_vendored_bundle_with_a_clear_error_without_any(monkeypatch) -> None:
    import sys

    from flock_env import viewer

    viewer._plotly_js_packed.cache_clear()
    packed, version = viewer._plotly_js_packed()
    js = gzip.decompress(base64.b64decode(packed))
    assert js.startswith(b"/**\n* plotly.js (gl3d - minified) v") and version.count(".") == 2
    monkeypatch.setattr(viewer, "VENDORED_PLOTLY", "_vendor/missing.js")
    monkeypatch.setitem(sys.modules, "plotly.offline", None)  # and no plotly package
    viewer._plotly_js_packed.cache_clear()
    with pytest.raises(ImportError, match="missing from this installation"):
        page_html(_synthetic(10, 2, ()))
    viewer._plotly_js_packed.cache_clear()
