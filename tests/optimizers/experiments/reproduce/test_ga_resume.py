"""The metric ga target records its GA runs as topological-ga does: a re-run reads them back."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from optimizers.experiments.reproduce import common, ga
from optimizers.experiments.reproduce.rundirs import RUNS


def _settings(out: Path) -> common.Settings:
    return common.Settings(
        out=out, trials=3, side_trials=3, params={"n_agents": 30, "n_samples": 2}, n_max=4,
        generations=1, ga_runs=2, ga_trials=2, borders=("none",), progress=False,
    )  # fmt: skip


def _strip(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in ("wall_seconds", "meta")}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def test_a_rerun_of_the_ga_target_reads_its_runs_back(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    first = ga.run(_settings(tmp_path))
    dirs = sorted((tmp_path / RUNS / ga.FILE).glob("ga-seed*"))
    assert [d.name.split("-")[1] for d in dirs] == ["seed0", "seed1"]
    assert all((d / "result.json").is_file() for d in dirs)

    def no_search(*a: Any, **k: Any) -> Any:
        raise AssertionError("a finished GA run was computed again")

    monkeypatch.setattr(ga, "_run_one", no_search)
    again = ga.run(_settings(tmp_path))
    assert _strip(again["runs"]) == _strip(first["runs"])
    assert again["best_run"] == first["best_run"]
