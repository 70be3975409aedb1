"""docs/ARCHITECTURE.md: its recipes hold (an env option reaches every layer; targets' shape)."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import gymnasium as gym
import pytest

from optimizers import FlockObjective, RunConfig, run

DOC = Path(__file__).resolve().parents[2] / "docs" / "ARCHITECTURE.md"


def test_the_page_names_the_tests_that_follow_its_recipes():
    text = DOC.read_text(encoding="utf-8")
    for name in ("test_recipe.py", "test_env_option_recipe", "test_reproduce_target_recipe"):
        assert name in text


def test_env_option_recipe(tmp_path):
    # A model parameter set once reaches the env, the objective and the run's config.
    env = gym.make("Flock-Metric-v0", n_agents=12, n_samples=3)
    assert env.unwrapped.params.n_agents == 12
    env.close()
    obj = FlockObjective("Flock-Metric-v0", trials=1, n_agents=12, n_samples=3)
    assert obj.params.n_agents == 12 and obj.params.n_samples == 3
    obj.close()
    config = RunConfig("random", env_kwargs={"n_agents": 12, "n_samples": 3},
                       hyperparameters={"batch_size": 2}, budget_episodes=2, trials=1,
                       heldout_trials=2, out=tmp_path)  # fmt: skip
    result = run(config)
    assert result.env_kwargs == {"n_agents": 12, "n_samples": 3}
    assert json.loads((tmp_path / "config.json").read_text())["env_kwargs"]["n_agents"] == 12
    with pytest.raises(TypeError, match="bogus"):
        gym.make("Flock-Metric-v0", bogus=1)


def test_reproduce_target_recipe():
    from optimizers.reproduce.report import ROWS
    from optimizers.reproduce.runner import ALL_TARGETS

    for name, module in ALL_TARGETS.items():
        assert callable(importlib.import_module(module).run), name
        assert name in ROWS, name


# ------------------------------------------------------------- the size rule
PACKAGE = DOC.parents[1] / "optimizers"
#: Longest function allowed (lines, decorators excluded), docs/ARCHITECTURE.md's rule.
MAX_FUNCTION_LINES = 80
#: Longest file allowed per folder: an algorithm file is about 200 lines (its
#: update rule in docstrings and comments included), other files have one purpose.
MAX_FILE_LINES = {"algorithms": 250, "common": 400, "rl": 300, "cli": 250}
#: Folders not yet held to the rule, and why (each is another helper's this session).
EXEMPT = {
    "anytime": "issue 12: s5-anytime's folder; run_one is 89 lines",
    "evaluation": "issue 12: s5-layout's folder (backends.py 403 lines), being moved",
    "nu": "issue 12: s5-layout's folder (run_nu 114, analyse 95 lines), being moved",
    "reproduce": "issue 12: s5-layout splits report.py (1,104 lines) and common.py (799)",
    "runs": "issue 12: s5-layout's folder (driver.optimize 86, replay.evaluate 82 lines)",
    "objective.py": "issue 12: s5-layout moves it into evaluation/ (519 lines)",
}


def _sources() -> list[Path]:
    return sorted(
        p for p in PACKAGE.rglob("*.py")
        if p.relative_to(PACKAGE).parts[0] not in EXEMPT
    )  # fmt: skip


def test_no_function_over_80_lines() -> None:
    import ast

    long = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1  # type: ignore[operator]
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(PACKAGE)}:{node.name} ({n} lines)")
    assert not long, long


def test_files_of_the_ruled_folders_are_small() -> None:
    big = []
    for path in _sources():
        folder = path.relative_to(PACKAGE).parts[0]
        n = len(path.read_text(encoding="utf-8").splitlines())
        if n > MAX_FILE_LINES.get(folder, 400):
            big.append(f"{path.relative_to(PACKAGE)} ({n} lines)")
    assert not big, big
