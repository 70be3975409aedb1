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
    from optimizers.experiments.reproduce.rows import ROWS
    from optimizers.experiments.reproduce.runner import ALL_TARGETS

    for name, module in ALL_TARGETS.items():
        target = importlib.import_module(module)
        assert callable(target.run) and target.NAME == name, name
        assert isinstance(target.FILE, str), name
        builder = ROWS[name]  # its report builder, in a module of its own under rows/
        assert builder.__module__.startswith("optimizers.experiments.reproduce.rows."), name
        assert builder.__name__ == "rows", name
    assert len({f.__module__ for f in ROWS.values()}) >= len(ALL_TARGETS) - 1  # survey shares


def test_the_layout_has_one_home_per_rule():
    # The rules of the page's table live where it says, and nowhere else is a copy.
    from optimizers.evaluation import batch, stats
    from optimizers.experiments.nu import samples as nu_samples
    from optimizers.experiments.nu import stats as nu_stats
    from optimizers.experiments.reproduce import common

    assert common.trial_states is batch.trial_states
    assert common.rate is stats.wilson_rate and nu_stats.rate is stats.wilson_rate
    assert common.mean_sem is stats.nan_mean_sem_sd and nu_samples.mean_sem is stats.nan_mean_sem_sd


def test_only_the_figure_modules_import_matplotlib():
    # Figures are Figure objects saved to files; nothing else imports matplotlib
    root = DOC.parents[1] / "optimizers"
    figures = {
        "plots.py",
        "experiments/reproduce/figures.py",
        "experiments/nu/plots.py",
        "rl/controller/plots.py",
        "anytime/summary.py",
    }
    importers = {
        str(p.relative_to(root))
        for p in root.rglob("*.py")
        if "matplotlib" in p.read_text(encoding="utf-8")
        and any(line.lstrip().startswith(("import matplotlib", "from matplotlib"))
                for line in p.read_text(encoding="utf-8").splitlines())
    }  # fmt: skip
    assert importers == figures
    for name in figures:
        assert "matplotlib.use(" not in (root / name).read_text(encoding="utf-8")


# ------------------------------------------------------------- the size rule
PACKAGE = DOC.parents[1] / "optimizers"
#: Longest function allowed (lines, decorators excluded), docs/ARCHITECTURE.md's rule.
MAX_FUNCTION_LINES = 80
#: Longest file allowed per folder: an algorithm file is about 200 lines (its
#: update rule in docstrings and comments included), other files have one purpose.
MAX_FILE_LINES = {"algorithms": 250, "common": 400, "rl": 300, "cli": 250}
#: Folders not yet held to the rule, and why (each is another helper's this session).
EXEMPT = {
    "anytime": "issue 12: run_one is 89 lines (the anytime study's one run)",
    "runs": "issue 12: driver.optimize 86 (37 of them docstring), replay.evaluate 82 lines",
}
#: Single functions still over the limit, and why (issue 12 lists them as left).
LONG_FUNCTIONS = {
    "experiments/reproduce/flags.py:configure": "the argparse flag table of reproduce (85)",
    "experiments/reproduce/mechanism.py:diagnose": "one frame-by-frame watch loop (88)",
    "experiments/reproduce/mechanism.py:_plot": "six panels of one figure (81)",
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
                name = f"{path.relative_to(PACKAGE)}:{node.name}"
                if n > MAX_FUNCTION_LINES and name not in LONG_FUNCTIONS:
                    long.append(f"{name} ({n} lines)")
    assert not long, long


def test_files_of_the_ruled_folders_are_small() -> None:
    big = []
    for path in _sources():
        folder = path.relative_to(PACKAGE).parts[0]
        n = len(path.read_text(encoding="utf-8").splitlines())
        if n > MAX_FILE_LINES.get(folder, 400):
            big.append(f"{path.relative_to(PACKAGE)} ({n} lines)")
    assert not big, big


def test_importing_the_experiments_runs_no_subprocess():
    # No side effects at import: the reproduce modules ask git for the commit
    # only when a run starts (output.start_commit), not when they are imported.
    import subprocess
    import sys

    code = (
        "import subprocess\n"
        "calls = []\n"
        "subprocess.run = lambda *a, **k: calls.append(a)\n"
        "import optimizers.experiments.reproduce.runner, optimizers.experiments.reproduce.common\n"
        "import optimizers.anytime.summary\n"
        "assert not calls, calls\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
