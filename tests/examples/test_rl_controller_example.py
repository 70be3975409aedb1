"""examples/rl_controller.py trains, resumes and compares on a tiny budget."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
TINY = ["--env-kwarg", "n_agents=12", "--env-kwarg", "n_samples=4"]


def test_rl_controller_example(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    spec = importlib.util.spec_from_file_location("rl_controller", EXAMPLES / "rl_controller.py")
    assert spec is not None and spec.loader is not None
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    for algo in ("ppo", "sac"):
        argv = ["train", "--algo", algo, "--steps", "320", "--eval-every", "320",
                "--n-envs", "2", "--heldout-trials", "3", "--out", str(tmp_path / algo),
                "--quiet", *TINY]  # fmt: skip
        assert ex.main(argv) == 0
    runs = f"{tmp_path / 'ppo'},{tmp_path / 'sac'}"
    assert ex.main(["compare", "--runs", runs, "--out", str(tmp_path / "cmp")]) == 0
    rec = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert rec["trials"] == 3 and set(rec["rows"]) == {"J*", "J* float32", "ppo", "sac"}
    for name in ("ppo", "sac"):
        row = rec["rows"][name]
        assert row["steps"] == 320 and 0.0 <= row["gamma"] <= 1.0
        assert row["paired_vs_J*"]["trials"] == 3
        assert (tmp_path / "cmp" / f"j_t_{name}.png").stat().st_size > 0
    assert (tmp_path / "cmp" / "learning_curves.png").stat().st_size > 0
    assert "| J* (constant; objective " in (tmp_path / "cmp" / "compare.md").read_text()
