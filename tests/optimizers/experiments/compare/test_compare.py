"""`flock-opt compare`: tiny comparisons, resume, skipping, summaries, bad input."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from optimizers import cli
from optimizers.cli import compare as compare_cli
from optimizers.experiments import compare as cmp
from optimizers.experiments.compare import summary

TINY = ["--env-kwarg", "n_agents=12", "--env-kwarg", "n_samples=4"]
BASE = ["--seeds", "2", "--budget-episodes", "12", "--trials", "2", "--heldout-trials", "3",
        "--quiet", *TINY]  # fmt: skip


def _run(out: Path, *extra: str, optimizers: str = "random,cmaes,ga-fit:ga") -> int:
    return compare_cli.main(["--optimizers", optimizers, "--out", str(out), *BASE, *extra])


def _read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cmp")
    assert _run(out, "--hp", "ga-fit.init_rounds=1") == 0
    return out


def test_tiny_comparison_writes_every_file(finished: Path) -> None:
    for name in ("compare.json", "per_run.csv", "summary.csv", "summary.md", "convergence.png"):
        assert (finished / name).stat().st_size > 0, name
    per_run = _read_csv(finished / "per_run.csv")
    assert sorted((r["optimizer"], r["seed"]) for r in per_run) == sorted(
        (o, str(s)) for o in ("random", "cmaes", "ga-fit") for s in (0, 1)
    )
    summary = {r["optimizer"]: r for r in _read_csv(finished / "summary.csv")}
    assert list(summary) == ["random", "cmaes", "ga-fit"]
    for label, row in summary.items():
        assert row["runs"] == "2"
        g = [float(r["heldout_gamma"]) for r in per_run if r["optimizer"] == label]
        assert float(row["gamma_median"]) == pytest.approx(np.median(g))
        assert float(row["gamma_q25"]) <= float(row["gamma_median"]) <= float(row["gamma_q75"])
        assert 0.0 <= float(row["feasible_rate"]) <= 1.0
        assert float(row["wall_total_s"]) > 0
    # Each run is an ordinary optimize run directory with the comparison's settings.
    config = json.loads((finished / "runs" / "ga-fit" / "seed1" / "config.json").read_text())
    assert config["optimizer"] == "ga" and config["seed"] == 1
    assert config["budget_episodes"] == 12 and config["trials"] == 2
    assert config["hyperparameters"] == {"init_rounds": 1}
    assert config["env_kwargs"] == {"n_agents": 12, "n_samples": 4}
    result = json.loads((finished / "runs" / "random" / "seed0" / "result.json").read_text())
    assert result["episodes"] >= 12
    md = (finished / "summary.md").read_text()
    assert "| ga-fit |" in md and "held-out gamma median [IQR]" in md


def test_rerun_skips_finished_runs(finished: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    before = (finished / "runs" / "cmaes" / "seed0" / "history.csv").read_bytes()

    def fail(argv):  # pragma: no cover - must not be reached
        raise AssertionError(f"a finished run was run again: {argv}")

    monkeypatch.setattr(cli, "main", fail)
    assert _run(finished, "--hp", "ga-fit.init_rounds=1") == 0
    assert (finished / "runs" / "cmaes" / "seed0" / "history.csv").read_bytes() == before


def test_settings_of_a_comparison_are_fixed(finished: Path, capsys) -> None:
    code = compare_cli.main(["--optimizers", "random", "--out", str(finished), "--seeds", "2",
                     "--budget-episodes", "20", "--trials", "2", "--heldout-trials", "3",
                     "--quiet", *TINY])  # fmt: skip
    assert code == 2
    assert "budget_episodes=12, not 20" in capsys.readouterr().err
    # Other hyperparameters than a recorded run's are refused too.
    assert _run(finished, "--hp", "ga-fit.init_rounds=2") == 2
    assert "init_rounds" in capsys.readouterr().err


def test_interrupted_run_is_resumed(tmp_path: Path) -> None:
    assert _run(tmp_path, optimizers="random") == 0
    run = tmp_path / "runs" / "random" / "seed1"
    first = json.loads((run / "result.json").read_text())
    # As if killed after the first batch: no result, the later history rows lost.
    (run / "result.json").unlink()
    lines = (run / "history.csv").read_text().splitlines(keepends=True)
    (run / "history.csv").write_text("".join(lines[:3]))
    assert _run(tmp_path, optimizers="random") == 0
    again = json.loads((run / "result.json").read_text())
    for r in (first, again):
        r.pop("wall_seconds")
    assert again == first
    rows = _read_csv(run / "history.csv")
    keys = [(r["stage"], r["ask"], r["index"]) for r in rows]
    assert len(keys) == len(set(keys))


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--optimizers", "ga,nope"], "unknown optimizer"),
        (["--optimizers", "ga,ga"], "twice"),
        (["--optimizers", "ga", "--hp", "population=3"], "NAME.KEY=VALUE"),
        (["--optimizers", "ga", "--hp", "cmaes.popsize=4"], "not in --optimizers"),
        (["--optimizers", "ga", "--env", "Flock-Nope-v0"], "unknown env id"),
        (["--optimizers", "ga", "--env-kwarg", "wingspan=1"], "unknown keyword"),
        (["--optimizers", "ga", "--threshold", "1.5"], "--threshold"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys, argv, message) -> None:
    code = compare_cli.main(
        [*argv, "--out", str(tmp_path / "x"), "--budget-episodes", "8", "--quiet"]
    )
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("flock-opt: error:") and message in err and "\n" not in err


def test_add_parser_plugs_into_the_cli() -> None:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    if "compare" not in sub.choices:
        compare_cli.add_parser(sub)
    args = parser.parse_args(["compare", "--budget-episodes", "40", "--out", "d"])
    assert args.func is compare_cli.cmd_compare and args.seeds == 5
    assert args.optimizers == "ga,cmaes,sa,random,ppo"


def test_budget_aware_defaults() -> None:
    cfg = cmp.CompareConfig(optimizers=("sa", "random", "ga", "x:sa"), seeds=(0,),
                            env_id="Flock-Metric-v0", budget_episodes=800, trials=8,
                            hyperparameters={"x": {"n_chains": 4}})  # fmt: skip
    # ceil(800 / (8 chains x 8 trials)); the driver trims the 13th step to the budget.
    assert cfg.run_hyperparameters("sa") == {"n_steps": 13}
    assert cfg.run_hyperparameters("x") == {"n_chains": 4, "n_steps": 25}
    assert cfg.run_hyperparameters("random") == {"batch_size": cmp.RANDOM_BATCH}
    assert cfg.run_hyperparameters("ga") == {}
    assert cfg.labels == ("sa", "random", "ga", "x") and cfg.registry_name("x") == "sa"


def _summary(eps: list[int], fit: list[float], ok: list[bool]) -> cmp.RunSummary:
    best = np.maximum.accumulate(np.where(ok, fit, -np.inf))
    return cmp.RunSummary(
        optimizer="o", seed=0, gamma=0.5, gamma_sem=0.0, feasible=True, fc=0.0,
        breakup_rate=0.0, episodes=eps[-1], evaluations=len(eps), wall_seconds=1.0,
        episodes_to_threshold=None, weights=(1.0,), curve_episodes=np.array(eps),
        curve_best=best,
    )  # fmt: skip


def test_convergence_curves_are_best_feasible_so_far() -> None:
    r = _summary([8, 16, 24, 32], [0.6, 0.4, 0.9, 0.7], [False, True, True, True])
    c = cmp.convergence_curves([r], [0, 8, 15, 16, 30, 100])[0]
    assert c[:3].tolist() == [-np.inf, -np.inf, -np.inf]  # the 0.6 was infeasible
    assert c[3:].tolist() == [0.4, 0.9, 0.9]


def test_median_with_never_reached_runs() -> None:
    assert summary._median_with_inf([100, 200, math.inf]) == 200
    assert summary._median_with_inf([100, math.inf]) == math.inf
    assert summary._median_with_inf([100, 300]) == 200
    q25, med, q75 = summary._quantiles([0.4, 0.5, 0.6, 0.7])
    assert (q25, med, q75) == pytest.approx((0.475, 0.55, 0.625))


def test_rl_rows_are_placed_in_the_budget_currency() -> None:
    from types import SimpleNamespace

    rows = [SimpleNamespace(phase="train")] * 4 + [SimpleNamespace(phase="eval")] * 2
    eps = np.array([1, 2, 3, 4, 5, 6])
    # 4 short training episodes that cost 2 full episodes of steps, then 2 evaluations.
    out = summary._policy_episodes(rows, eps, spent=2 + 2)
    assert out.tolist() == [1, 1, 2, 2, 3, 4]
    # Rows already in the budget currency (or of ask/tell optimisers) are kept.
    assert summary._policy_episodes(rows, eps * 3, spent=4).tolist() == (eps * 3).tolist()
    ask_tell = [SimpleNamespace(phase="init")] * 3
    assert summary._policy_episodes(ask_tell, np.array([8, 16, 24]), 24).tolist() == [8, 16, 24]


def test_ray_address_is_checked_before_any_run(tmp_path: Path, capsys) -> None:
    argv = ["--optimizers", "random", "--out", str(tmp_path / "x"), "--budget-episodes", "8",
            "--quiet", "--ray-address", "127.0.0.1:6379"]  # fmt: skip
    assert compare_cli.main(argv) == 2
    assert "--ray-address needs --backend ray" in capsys.readouterr().err
    pytest.importorskip("ray")
    assert compare_cli.main([*argv[:-1], "127.0.0.1:1", "--backend", "ray"]) == 2
    assert "cannot reach a Ray cluster" in capsys.readouterr().err
    assert not (tmp_path / "x" / "runs").exists()


@pytest.mark.parametrize("budget", [16, 48])
def test_every_optimizer_spends_95_to_100_percent_and_compare_reports_it(
    tmp_path: Path, budget: int
) -> None:
    argv = ["--optimizers", "ga,cmaes,sa,random", "--out", str(tmp_path), "--seeds", "1",
            "--budget-episodes", str(budget), "--trials", "2", "--heldout-trials", "3",
            "--quiet", *TINY]  # fmt: skip
    assert compare_cli.main(argv) == 0
    per_run = _read_csv(tmp_path / "per_run.csv")
    assert sorted(r["optimizer"] for r in per_run) == ["cmaes", "ga", "random", "sa"]
    for r in per_run:
        assert 0.95 * budget <= int(r["episodes"]) <= budget, r
        assert r["heldout_episodes"] == "3"
        result = json.loads(
            (tmp_path / "runs" / r["optimizer"] / "seed0" / "result.json").read_text()
        )
        assert result["episodes"] == int(r["episodes"])
        rows = _read_csv(tmp_path / "runs" / r["optimizer"] / "seed0" / "history.csv")
        assert sum(int(h["trials"]) for h in rows if h["stage"] == "search") == int(r["episodes"])
    md = (tmp_path / "summary.md").read_text()
    assert "episodes spent [min, max]" in md and "Columns." in md


def test_every_registry_entry_is_accepted_by_compare() -> None:
    from optimizers.common.registry import available
    from optimizers.experiments.compare.config import _check_config

    names = available()
    assert {"ga", "cmaes", "sa", "random", "ppo", "sac", "ppo-shared"} <= set(names)
    cfg = cmp.CompareConfig(optimizers=names, seeds=(0,), env_id="Flock-Metric-PerAgent-v0",
                            budget_episodes=8, trials=2)  # fmt: skip
    _check_config(cfg)  # raises CompareError for an unknown name
