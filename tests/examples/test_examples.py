"""The examples of the comparison issue run end to end on tiny budgets."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
TINY = ["--env-kwarg", "n_agents=12", "--env-kwarg", "n_samples=4"]


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_compare_optimizers_example(tmp_path: Path) -> None:
    ex = _load("compare_optimizers")
    code = ex.main(["--optimizers", "random,cmaes", "--seeds", "2", "--budget", "8",
                    "--budget-topological", "4", "--trials", "2", "--heldout-trials", "2",
                    "--out", str(tmp_path), "--quiet", *TINY])  # fmt: skip
    assert code == 0
    for model, budget in (("metric", 8), ("topological", 4)):
        cfg = json.loads((tmp_path / model / "compare.json").read_text())
        assert cfg["budget_episodes"] == budget
        assert cfg["env_id"] == f"Flock-{model.capitalize()}-v0"
        assert (tmp_path / model / "convergence.png").is_file()
    readme = (tmp_path / "README.md").read_text()
    assert "## metric: Flock-Metric-v0" in readme and "## topological:" in readme


def test_rl_agent_weights_example(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    ex = _load("rl_agent_weights")
    argv = ["--budget", "2", "--heldout-trials", "3", "--n-envs", "1", "--n-steps", "8",
            "--batch-size", "8", "--eval-episodes", "1", "--checkpoint-episodes", "1",
            "--hidden", "8", "--baseline-metric", "0.19,0.895,1", "--out", str(tmp_path),
            "--quiet", *TINY, "--env-kwarg", "n_max=6"]  # fmt: skip
    assert ex.main(argv) == 0
    for model, K in (("metric", 3), ("topological", 4)):
        out = tmp_path / model
        rec = json.loads((out / "results.json").read_text())
        assert set(rec["results"]) == {"policy", "constant-best", "constant-mean"}
        for st in rec["results"].values():
            assert st["trials"] == 3 and len(st["gamma"]) == 6
            assert all(0.0 <= g <= 1.0 for g in st["gamma"])
            assert 0.0 <= st["fc"] <= 1.0 and 0.0 <= st["breakup_rate"] <= 1.0
        assert len(rec["j_theta"]["profile"]) == K
        assert np.allclose(np.sum(rec["j_theta"]["profile"], axis=0)[
            np.asarray(rec["j_theta"]["agents_per_bin"]) > 0], 1.0)  # fmt: skip
        for name in ("gamma_n.png", "j_theta_phi.png", "j_theta.png", "results.md"):
            assert (out / name).stat().st_size > 0
        assert (out / "ppo-shared" / "model.zip").is_file()
    assert json.loads((tmp_path / "metric" / "results.json").read_text())["baseline_source"] == (
        "--baseline-metric"
    )
    # A second run loads the trained policies instead of training again.
    before = (tmp_path / "metric" / "ppo-shared" / "model.zip").stat().st_mtime_ns
    assert ex.main([*argv, "--models", "metric"]) == 0
    assert (tmp_path / "metric" / "ppo-shared" / "model.zip").stat().st_mtime_ns == before
