"""`flock-opt view` and the `--record` option of `evaluate` and `optimize`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flock_env.record import load
from optimizers.cli import main

SMALL = ["--env-kwarg", "n_agents=30", "--env-kwarg", "n_samples=10"]


def test_evaluate_record_is_the_evaluated_trials_and_view_writes_the_page(tmp_path, capsys) -> None:
    out = tmp_path / "v"
    code = main(["evaluate", "--weights", "0.19,0.895,1", "--trials", "2", "--nmax", "3",
                 "--record", "2", "--out", str(out), *SMALL])  # fmt: skip
    assert code == 0
    result = json.loads((out / "evaluate.json").read_text())
    rec = load(out / "episode.npz")
    assert list(rec.seeds) == result["seeds"][:2]
    assert rec.env_id == "Flock-Metric-v0" and rec.n_agents == 30
    # The recorded trials are the evaluated ones: their gamma(n) are evaluate's.
    per_trial = np.nanmean(rec.gamma, axis=0)  # (2, n_max), each trial's mean of valid samples
    np.testing.assert_allclose(per_trial.mean(axis=0), result["gamma"], rtol=0, atol=1e-12)
    assert rec.info["headline"]["gamma(1) ="] == pytest.approx(result["gamma"][0])
    capsys.readouterr()
    assert main(["view", str(out / "episode.npz")]) == 0
    page = out / "episode.html"
    assert page.is_file() and str(page) in capsys.readouterr().out
    assert main(["view", str(out / "episode.npz"), "--out", str(tmp_path / "p.html")]) == 0
    assert (tmp_path / "p.html").read_text(encoding="utf-8") == page.read_text(encoding="utf-8")


def test_view_errors_are_one_line(tmp_path, capsys) -> None:
    assert main(["view", str(tmp_path / "missing.npz")]) == 2
    assert "no such recording" in capsys.readouterr().err
    bad = tmp_path / "bad.npz"
    np.savez(bad, a=np.zeros(1))
    assert main(["view", str(bad)]) == 2
    assert "not a flock-opt recording" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["evaluate", "--weights", "1,1,1", "--record", "0", "--out", str(tmp_path)])


def test_optimize_record_is_a_heldout_trial_of_the_recommendation(tmp_path) -> None:
    out = tmp_path / "run"
    args = ["--optimizer", "random", "--budget-episodes", "4", "--trials", "2"]
    args += ["--heldout-trials", "2", "--record", "--out", str(out), "--quiet", *SMALL]
    code = main(["optimize", *args])
    assert code == 0
    result = json.loads((out / "result.json").read_text())
    rec = load(out / "episode.npz")
    assert list(rec.seeds) == result["heldout"]["seeds"][:1]
    np.testing.assert_allclose(rec.J[0, 0], result["x"])
    g = rec.gamma[:, 0, 0]
    trial_gamma = np.nanmean(g) if np.isfinite(g).any() else 1 / 3
    assert trial_gamma == pytest.approx(result["heldout"]["gammas"][0], abs=1e-12)
