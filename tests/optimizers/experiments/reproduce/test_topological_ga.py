"""topological-ga resumes: finished runs are read back, an interrupted one replays its history.

One uninterrupted run (module fixture: 2 GA seeds of one generation, SA beside
each, 30 agents, 2 trials per fitness) is copied for each test; the test
removes what an interruption would have lost, or changes a setting, runs the
target again and counts what it simulated.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from optimizers.evaluation.objective import FlockObjective
from optimizers.experiments.reproduce import common, ga, topological_ga
from optimizers.experiments.reproduce.rundirs import key_hash, run_path


def _settings(out: Path, **kw: Any) -> common.Settings:
    base: dict[str, Any] = {
        "trials": 3,
        "side_trials": 3,
        "params": {"n_agents": 30, "n_samples": 2},
        "n_max": 4,
        "generations": 1,
        "ga_runs": 2,
        "ga_trials": 2,
        "baselines": ("sa",),
        "borders": ("none",),
        "progress": False,
    }
    return common.Settings(out=out, **{**base, **kw})


def _strip(value: Any) -> Any:
    """The value without its wall times (the one thing a resumed run may change)."""
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in ("wall_seconds", "meta")}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _run_dir(out: Path, name: str) -> Path:
    (path,) = (out / topological_ga.RUNS / topological_ga.FILE).glob(f"{name}-*")
    return path


def _count(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """Count the candidates simulated by FlockObjective and the runs computed by run_ga."""
    seen: dict[str, Any] = {"candidates": 0, "runs": []}
    evaluate, run_one = FlockObjective.evaluate, ga._run_one

    def counting_evaluate(self: FlockObjective, candidates: Any, *a: Any, **k: Any) -> Any:
        out = evaluate(self, candidates, *a, **k)
        seen["candidates"] += len(out)
        return out

    def counting_run_one(*a: Any, **k: Any) -> Any:
        seen["runs"].append((a[3], a[2]))  # (optimizer, seed)
        return run_one(*a, **k)

    monkeypatch.setattr(FlockObjective, "evaluate", counting_evaluate)
    monkeypatch.setattr(ga, "_run_one", counting_run_one)
    return seen


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("topological-ga")
    return out, topological_ga.run(_settings(out))


@pytest.fixture
def copy(finished: tuple[Path, dict[str, Any]], tmp_path: Path) -> Path:
    shutil.copytree(finished[0], tmp_path / "out")
    return tmp_path / "out"


def _search_rows(run_dir: Path) -> list[str]:
    return (run_dir / "history.csv").read_text().splitlines()[1:]


def _asks(run_dir: Path) -> int:
    """The asks of a run's search (one FlockObjective.evaluate call each at these sizes)."""
    return len({row.split(",")[2] for row in _search_rows(run_dir)})


def test_every_run_is_recorded_in_its_run_directory(finished: tuple[Path, dict]) -> None:
    out, payload = finished
    for r in [*payload["runs"], *payload["baselines"]]:
        d = _run_dir(out, f"{r['optimizer']}-seed{r['seed']}")
        assert json.loads((d / "result.json").read_text()) == {
            k: v for k, v in r.items() if k != "weight_order"
        }
        key = json.loads((d / "config.json").read_text())["key"]
        assert d == run_path(d.parent, key) and d.name.endswith(key_hash(key))
        assert (key["seed"], key["heldout_trials"], key["trials"]) == (r["seed"], 3, 2)
        assert len(_search_rows(d)) == r["evaluations"]
    assert [(r["optimizer"], r["seed"]) for r in payload["baselines"]] == [("sa", 0), ("sa", 1)]


def test_a_rerun_computes_only_what_an_interruption_lost(
    finished: tuple[Path, dict], copy: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The interruption: GA seed 1 killed mid-search (half its history kept, no
    # result.json), SA seed 1 never started, the target's JSON never written.
    (copy / "topological_ga.json").unlink()
    ga1, sa1 = _run_dir(copy, "ga-seed1"), _run_dir(copy, "sa-seed1")
    rows = _search_rows(ga1)
    kept = len(rows) // 2
    header = (ga1 / "history.csv").read_text().splitlines()[0]
    (ga1 / "history.csv").write_text("\n".join([header, *rows[:kept]]) + "\n")
    (ga1 / "result.json").unlink()
    lost = len(rows) - kept + len(_search_rows(sa1))
    shutil.rmtree(sa1)
    seen = _count(monkeypatch)
    again = topological_ga.run(_settings(copy))
    assert sorted(seen["runs"]) == [("ga", 1), ("sa", 1)]
    assert seen["candidates"] == lost  # the GA seed 1's recorded half was replayed
    assert _strip(again) == _strip(finished[1])
    files = [json.loads((d / "topological_ga.json").read_text()) for d in (finished[0], copy)]
    assert _strip(files[0]) == _strip(files[1])


def test_a_run_killed_mid_search_resumes_where_it_stopped(
    finished: tuple[Path, dict], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A Ctrl-C half-way through GA seed 1's search (after GA seed 0 and SA
    # seed 0 finished; one simulation call per ask), then the same command again.
    out = tmp_path / "out"
    asks = [_asks(_run_dir(finished[0], n)) for n in ("ga-seed0", "sa-seed0", "ga-seed1")]
    kill = asks[0] + asks[1] + asks[2] // 2
    evaluate, calls = FlockObjective.evaluate, [0]

    def interrupted(self: FlockObjective, *a: Any, **k: Any) -> Any:
        calls[0] += 1
        if calls[0] == kill:
            raise KeyboardInterrupt
        return evaluate(self, *a, **k)

    monkeypatch.setattr(FlockObjective, "evaluate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        topological_ga.run(_settings(out))
    monkeypatch.setattr(FlockObjective, "evaluate", evaluate)
    assert not (out / "topological_ga.json").exists()
    ga1 = _run_dir(out, "ga-seed1")
    assert not (ga1 / "result.json").exists()
    recorded = len(_search_rows(ga1))
    assert recorded > 0
    total = sum(r["evaluations"] for r in [*finished[1]["runs"], *finished[1]["baselines"]])
    before = sum(len(_search_rows(_run_dir(out, n))) for n in ("ga-seed0", "sa-seed0"))
    seen = _count(monkeypatch)
    again = topological_ga.run(_settings(out))
    assert sorted(seen["runs"]) == [("ga", 1), ("sa", 1)]
    assert seen["candidates"] == total - before - recorded
    assert _strip(again) == _strip(finished[1])


def test_a_changed_setting_does_not_reuse_a_stale_run(
    copy: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen = _count(monkeypatch)
    topological_ga.run(_settings(copy, batch=16))  # changes no number: every run read back
    assert seen["runs"] == [] and seen["candidates"] == 0
    old = sorted(p.name for p in (copy / "runs" / "topological_ga").iterdir())
    data = topological_ga.run(_settings(copy, ga_runs=1, side_trials=4))
    assert seen["runs"] == [("ga", 0), ("sa", 0)]  # other held-out trials: computed afresh
    assert data["runs"][0]["heldout"]["trials"] == 4
    new = sorted(p.name for p in (copy / "runs" / "topological_ga").iterdir())
    assert set(old) < set(new) and len(new) == len(old) + 2  # the old runs are kept


def test_a_run_directory_with_another_key_is_refused(copy: Path) -> None:
    config = _run_dir(copy, "sa-seed0") / "config.json"
    recorded = json.loads(config.read_text())
    recorded["key"]["trials"] = 99
    config.write_text(json.dumps(recorded))
    with pytest.raises(ValueError, match=r"sa-seed0-.*other settings \(trials=99, not 2\)"):
        topological_ga.run(_settings(copy))


def test_a_rerun_of_the_metric_ga_target_reads_its_runs_back(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The metric ga target records its GA runs the same way (<out>/runs/ga/)."""
    first = ga.run(_settings(tmp_path))
    dirs = sorted((tmp_path / topological_ga.RUNS / ga.FILE).glob("ga-seed*"))
    assert [d.name.split("-")[1] for d in dirs] == ["seed0", "seed1"]
    assert all((d / "result.json").is_file() for d in dirs)

    def no_search(*a: Any, **k: Any) -> Any:
        raise AssertionError("a finished GA run was computed again")

    monkeypatch.setattr(ga, "_run_one", no_search)
    again = ga.run(_settings(tmp_path))
    assert _strip(again["runs"]) == _strip(first["runs"])
    assert again["best_run"] == first["best_run"]
