"""The recipes for other libraries (examples/benchmark_*.py) run at tiny budgets."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
TINY = {"n_agents": 12, "n_samples": 3}


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _check(out: dict, dim: int, episodes: int) -> None:
    assert len(out["x"]) == dim and np.all(np.isfinite(out["x"]))
    assert np.all((np.array(out["x"]) >= 0.001) & (np.array(out["x"]) <= 0.999))
    assert 0.0 <= out["heldout_gamma"] <= 1.0
    assert isinstance(out["heldout_feasible"], bool)
    assert out["episodes"] == episodes


def test_scipy_differential_evolution_vectorized() -> None:
    out = _load("benchmark_scipy_de").run(maxiter=1, popsize=2, trials=2, heldout_trials=2,
                                           **TINY)  # fmt: skip
    # popsize x d members, initial generation + maxiter generations, 2 trials each.
    _check(out, 3, 2 * 3 * 2 * 2)


def test_nevergrad_ask_tell_with_constraint_violation() -> None:
    pytest.importorskip("nevergrad")
    out = _load("benchmark_nevergrad").run(budget=6, batch=3, trials=2, heldout_trials=2, **TINY)
    _check(out, 3, 6 * 2)


def test_optuna_tpe_with_constraints() -> None:
    pytest.importorskip("optuna")
    out = _load("benchmark_optuna").run(n_trials=6, batch=3, trials=2, heldout_trials=2, **TINY)
    _check(out, 3, 6 * 2)


def test_field_pays_experiment_runs_and_resumes(tmp_path: Path) -> None:
    ex = _load("benchmark_field_pays")
    argv = ["--budget", "14", "--seeds", "0", "--trials", "2", "--heldout-trials", "3",
            "--out", str(tmp_path), "--env-kwarg", "n_agents=12",
            "--env-kwarg", "n_samples=3"]  # fmt: skip
    assert ex.main(argv) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert set(s["rows"]) == {"constant", "field seed 0", "field-a00 seed 0", "shuffled seed 0"}
    assert (tmp_path / "fig_maps.png").stat().st_size > 0
    before = (tmp_path / "seed0.json").stat().st_mtime_ns
    assert ex.main(argv) == 0
    assert (tmp_path / "seed0.json").stat().st_mtime_ns == before


def test_field_controls_run_on_the_field_optima_and_resume(tmp_path: Path) -> None:
    fp = _load("benchmark_field_pays")
    tiny = ["--trials", "2", "--heldout-trials", "3", "--env-kwarg", "n_agents=12",
            "--env-kwarg", "n_samples=3"]  # fmt: skip
    runs = tmp_path / "pays"
    assert fp.main(["--budget", "14", "--seeds", "0", "--out", str(runs), *tiny]) == 0
    ex = _load("field_pays_controls")
    out = tmp_path / "controls"
    argv = ["--field-runs", str(runs), "--search", "field-metric-axi", "--search", "metric@1",
            "--budget", "12", "--seeds", "0", "--out", str(out), *tiny]  # fmt: skip
    assert ex.main(argv) == 0
    rows = json.loads((out / "summary.json").read_text())["rows"]
    axi_rows = {f"field-metric-axi search seed 0{c}"
                for c in ("", ", mirrored", ", swapped", ", a00 only")}  # fmt: skip
    assert set(rows) == {"constant", "field seed 0", "axisymmetric seed 0",
                         "metric search seed 1", *axi_rows}  # fmt: skip
    assert set(rows["axisymmetric seed 0"]) >= {"vs constant", "vs field"}
    assert len(rows["field-metric-axi search seed 0"]["x"]) == 9
    assert len(rows["metric search seed 1"]["x"]) == 3
    # The paired means are differences of the rows' gammas on the same trials.
    axi, fld = rows["axisymmetric seed 0"], rows["field seed 0"]
    assert axi["vs field"]["diff_mean"] == pytest.approx(axi["gamma"] - fld["gamma"], abs=1e-12)
    assert fld["vs constant"]["diff_mean"] == pytest.approx(
        fld["gamma"] - rows["constant"]["gamma"], abs=1e-12
    )
    seed_file = out / "search" / "metric" / "seed1.json"
    before = seed_file.stat().st_mtime_ns
    assert ex.main(argv) == 0
    assert seed_file.stat().st_mtime_ns == before


def test_field_controls_sa_search_and_the_axisymmetric_controls(tmp_path: Path) -> None:
    ex = _load("field_pays_controls")
    c = np.zeros((9, 3))
    c[0], c[2], c[6] = [0.1, 0.2, 0.3], [0.4, -0.5, 0.6], [-0.7, 0.8, 0.9]
    ctl = ex.axisymmetric_controls(c)
    np.testing.assert_array_equal(ctl["mirrored"][2], -c[2])
    np.testing.assert_array_equal(ctl["mirrored"][[0, 6]], c[[0, 6]])
    np.testing.assert_array_equal(ctl["swapped"][[2, 6]], c[[6, 2]])
    np.testing.assert_array_equal(ctl["a00 only"][0], c[0])
    assert not ctl["a00 only"][1:].any()
    # J_k(pi - theta) of the field is J_k(theta) of the mirrored one (Y_10 odd, Y_00, Y_20 even).
    from flock_env.field import real_harmonics

    d = np.random.default_rng(0).normal(size=(5, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    flip = d * np.array([1.0, 1.0, -1.0])  # theta -> pi - theta (polar axis z)
    np.testing.assert_allclose(real_harmonics(flip) @ c, real_harmonics(d) @ ctl["mirrored"],
                               atol=1e-12)  # fmt: skip
    tiny = ["--trials", "2", "--heldout-trials", "3", "--env-kwarg", "n_agents=12",
            "--env-kwarg", "n_samples=3"]  # fmt: skip
    out = tmp_path / "controls"
    argv = ["--field-runs", "none", "--search", "field-metric-axi:sa", "--budget", "32",
            "--seeds", "0", "--out", str(out), *tiny]  # fmt: skip
    assert ex.main(argv) == 0
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert "field seed 0" not in rows and "field-metric-axi sa search seed 0" in rows
    rec = json.loads((out / "search" / "field-metric-axi-sa" / "seed0.json").read_text())
    assert rec["method"] == "sa" and rec["episodes"] <= 32 and len(rec["x"]) == 9
    assert {"vs constant", "vs field"} <= set(rows["field-metric-axi sa search seed 0, mirrored"])
    with pytest.raises(SystemExit, match="METHOD"):
        ex.main(["--field-runs", "none", "--search", "metric:ga", "--out", str(out), *tiny])
