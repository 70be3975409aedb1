"""docs/ADDING_AN_OPTIMIZER.md: its code blocks, run as written, give a working optimiser."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from optimizers import make_optimizer, optimize
from optimizers.common.registry import REGISTRY
from optimizers.common.testing import QuadraticObjective

DOC = Path(__file__).resolve().parents[2] / "docs" / "ADDING_AN_OPTIMIZER.md"


@pytest.fixture(scope="module")
def recipe() -> dict:
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)
    assert len(blocks) == 3, "the recipe has three Python steps: class, register, check"
    namespace: dict = {"__name__": "recipe"}
    try:
        for code in blocks:
            # As a user runs it: without this test module's `from __future__` flags.
            exec(compile(code, str(DOC), "exec", dont_inherit=True), namespace)
        yield namespace
    finally:
        REGISTRY.pop("hill", None)


def test_the_recipe_runs_as_written(recipe: dict) -> None:
    result = recipe["result"]
    assert result.optimizer == "hill" and result.heldout is not None
    np.testing.assert_array_equal(result.x, result.best_seen_x)  # the incumbent


def test_the_recipe_optimizer_keeps_the_contract(recipe: dict) -> None:
    cls = recipe["HillClimber"]
    with pytest.raises(TypeError):
        cls(3, nope=1)
    with pytest.raises(ValueError, match="shrink"):
        cls(3, shrink=1.5)
    # The same seed gives the same run; the state dict restores it exactly.
    obj = QuadraticObjective(noise=0.05)
    a = make_optimizer("hill", 3, seed=1)
    optimize(a, obj, 128, seed=0, heldout_trials=0)  # two whole asks of 8 x 8 trials
    b = cls.from_state_dict(json.loads(json.dumps(a.state_dict())))
    X = a.ask()
    np.testing.assert_array_equal(b.ask(), X)
    res = optimize(make_optimizer("hill", 3, seed=0), obj, 203, seed=0, heldout_trials=0)
    assert res.episodes == 200 and res.stop == {"budget": 203}


def test_the_recipe_optimizer_runs_from_the_cli(recipe: dict, tmp_path: Path) -> None:
    from optimizers.cli import main

    argv = ["optimize", "--optimizer", "hill", "--budget-episodes", "12", "--trials", "2",
            "--heldout-trials", "2", "--out", str(tmp_path), "--quiet",
            "--env-kwarg", "n_agents=12", "--env-kwarg", "n_samples=4"]  # fmt: skip
    assert main(argv) == 0
    res = json.loads((tmp_path / "result.json").read_text())
    assert res["optimizer"] == "hill" and res["episodes"] == 12
