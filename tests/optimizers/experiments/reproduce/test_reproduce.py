"""Every reproduction target runs end to end on tiny settings and writes its JSON and PNGs.

One `reproduce all` run (module fixture) with tiny trial counts, a one-generation
GA and 40-frame observations of 30 agents; each test then checks one target's
files and keys. The numbers are meaningless at this size; the paper-scale runs
are in docs/REPRODUCTION.md.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from optimizers.experiments.reproduce import add_parser, common, main
from optimizers.experiments.reproduce.runner import ALL_TARGETS, build_parser
from optimizers.experiments.reproduce.targets import SMOKE_ARGS

TINY = list(SMOKE_ARGS)

FILES = {
    "table3": ("table3", ["table3_angular_maps"]),
    "j3-sweep": ("j3_sweep", ["j3_sweep"]),
    "ga": ("ga", ["ga_generations", "ga_best_weights", "ga_hist_gamma", "ga_hist_weights"]),
    "optimal-metric": (
        "optimal_metric",
        ["optimal_metric_gamma_n", "optimal_metric_r3", "optimal_metric_angular_map"],
    ),
    "topological": ("topological", ["topological_feasibility"]),
    "topological-survey": ("topological", ["topological_feasibility"]),
    "topological-mechanism": ("topological_mechanism", ["topological_mechanism"]),
    "topological-ga": ("topological_ga", []),
    "topological-optima": ("topological_optima", []),
    "structure": ("structure", ["structure"]),
    "border-bias": ("border_bias", ["border_bias"]),
}

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("reproduce")
    assert main(["all", "--out", str(d), *TINY]) == 0
    return d


def _load(out: Path, target: str) -> dict:
    stem, _ = FILES[target]
    return json.loads((out / f"{stem}.json").read_text())


def test_every_target_is_tested() -> None:
    assert set(FILES) == set(ALL_TARGETS)


@pytest.mark.parametrize("target", list(FILES))
def test_target_writes_json_and_figures(out: Path, target: str) -> None:
    data = _load(out, target)
    _, figs = FILES[target]
    for name in figs:
        png = out / f"{name}.png"
        assert png.is_file(), png
        assert png.read_bytes()[:8] == PNG_MAGIC
        assert f"{name}.png" in data["figures"]
    for name in data["figures"]:
        assert (out / name).is_file()
    meta = data["meta"]
    assert meta["settings"]["trials"] == 3
    assert "reproduce" in meta["command"]
    assert meta["wall_seconds"] > 0


def test_table3_keys(out: Path) -> None:
    data = _load(out, "table3")
    for case in ("crowded", "synchronized", "spread"):
        row = data[case]
        for key in ("gamma", "gamma_sd", "fc"):
            assert isinstance(row[key], float), (case, key)
        assert 0.0 <= row["gamma"] <= 1.0
        assert 0.0 <= row["fc"] <= 1.0
        assert row["trials"] == 3
    assert data["crowded"]["J"] == [1.0, 0.0, 0.0]


def test_j3_sweep_keys(out: Path) -> None:
    data = _load(out, "j3-sweep")
    assert data["j3"] == [0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0]
    assert len(data["gamma"]) == len(data["fc"]) == 10
    assert all(0.0 <= f <= 1.0 for f in data["fc"])


def test_ga_keys(out: Path) -> None:
    data = _load(out, "ga")
    assert len(data["runs"]) == 1
    run = data["runs"][0]
    assert run["stop"] == {"generations": 1}
    assert [g["generation"] for g in run["generations"]] == [0, 1]
    assert max(run["J"]) == pytest.approx(1.0)
    assert run["heldout"]["trials"] == 3


def test_optimal_metric_keys(out: Path) -> None:
    data = _load(out, "optimal-metric")
    row = data["paper_J"]
    assert row["J"] == list(common.PAPER_OPTIMAL_METRIC_J)
    assert row["n"] == list(range(1, 9))
    assert len(row["gamma"]) == len(row["r3"]) == 8
    # R^3(n) of the n-th neighbour distance grows with n.
    assert all(a <= b for a, b in zip(row["r3"], row["r3"][1:], strict=False))
    # The GA ran first in `all`, so its weights are simulated too.
    assert data["ga_J"]["J"] == _load(out, "ga")["best_J"]


def test_topological_keys(out: Path) -> None:
    data = _load(out, "topological")
    names = [r["reading"] for r in data["readings"]]
    assert names[0] == "faithful" and "collision-free" in names
    for r in data["readings"]:
        assert 0 <= r["feasible_weights"] <= r["weights"] == 2
        assert r["representative_J"] in data["survey_J"]
        assert len(r["representative"]["gamma"]) == 8
        assert set(r["representative"]["borders"]) == set(common.DEFAULT_BORDERS)


def test_topological_mechanism_keys(out: Path) -> None:
    data = _load(out, "topological-mechanism")
    assert next(iter(data["readings"])) == "faithful"
    for r in data["readings"].values():
        assert r["contacts"] == sum(r["geometry_counts"].values()) <= r["trials"] == 3
        assert 0.0 <= r["small_r0_pair_chance"] <= 1.0
        assert len(r["speed_spread"]) == len(r["speed_spread_t"])


def test_topological_ga_keys(out: Path) -> None:
    data = _load(out, "topological-ga")
    assert data["reading"] == {"reading": "collision-free"}
    assert [r["optimizer"] for r in data["runs"]] == ["ga"]
    # CMA-ES and SA ran at the episodes the GA seed spent.
    assert [b["optimizer"] for b in data["baselines"]] == ["cmaes", "sa"]
    for b in data["baselines"]:
        assert b["budget"] == max(data["runs"][0]["episodes"], 1)
    if data["best"] is not None:
        assert data["best"]["trials"] == 3
        assert data["best"]["weight_order"].count(">") == 3


def test_structure_keys(out: Path) -> None:
    data = _load(out, "structure")
    assert len(data["metric"]["Gamma"]) == len(data["r"])
    assert len(data["metric"]["g"]) == len(data["r"])
    aspect = data["metric"]["aspect"]
    assert aspect[0] == 1.0 and 1.0 <= aspect[1] <= aspect[2]


def test_border_bias_keys(out: Path) -> None:
    data = _load(out, "border-bias")
    assert set(data["box"]) == {"shortest", "longest", "random"}
    assert {"none", "sphere"} <= set(data["ellipsoid"])
    assert len(data["box"]["random"]["gamma"]) == len(data["n"]) == 8


def test_json_flag_prints_the_payload(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["border-bias", "--out", str(tmp_path), "--json", *TINY]) == 0
    printed = json.loads(capsys.readouterr().out)
    written = json.loads((tmp_path / "border_bias.json").read_text())
    assert printed["box"] == written["box"]


def test_results_do_not_depend_on_the_batch_size(tmp_path: Path) -> None:
    s1 = common.Settings(
        out=tmp_path, trials=3, params={"n_agents": 20, "n_samples": 2}, batch=1, progress=False
    )
    s3 = common.Settings(
        out=tmp_path, trials=3, params={"n_agents": 20, "n_samples": 2}, batch=3, progress=False
    )
    p = common.model_params("metric", s1)
    seeds = common.experiment_seeds(0, "test", 3)
    a = common.observe(p, (1.0, 5.0, 1.4), seeds, s1, n_max=3)
    b = common.observe(p, (1.0, 5.0, 1.4), seeds, s3, n_max=3)
    np.testing.assert_array_equal(a.gamma, b.gamma)
    np.testing.assert_array_equal(a.X, b.X)
    assert seeds == common.experiment_seeds(0, "test", 3)
    assert seeds != common.experiment_seeds(0, "other", 3)


def test_rate_interval() -> None:
    r = common.rate([True, False, False, False])
    assert r["p"] == 0.25
    assert r["ci_low"] < 0.25 < r["ci_high"]
    assert common.rate([False] * 10)["ci_low"] == 0.0


def test_bad_parameter_is_a_usage_error(tmp_path: Path) -> None:
    assert main(["table3", "--out", str(tmp_path), "--param", "no_such_field=1"]) == 2
    assert main(["table3", "--out", str(tmp_path), "--param", "n_agents=1"]) == 2
    with pytest.raises(SystemExit):
        build_parser().parse_args(["no-such-target"])


def test_add_parser_plugs_into_a_cli() -> None:
    parser = argparse.ArgumentParser(prog="flock-opt")
    add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["reproduce", "j3-sweep", "--trials", "7", "--json"])
    assert args.command == "reproduce"
    assert args.target == "j3-sweep" and args.trials == 7 and args.json
    assert callable(args.func)


def test_flock_opt_cli_runs_reproduce(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from optimizers import cli

    assert any(h.endswith("reproduce:add_parser") for h in cli.SUBCOMMANDS)
    assert cli.main(["reproduce", "border-bias", "--out", str(tmp_path), "--json", *TINY]) == 0
    assert json.loads(capsys.readouterr().out)["trials"] == 3
    assert (tmp_path / "border_bias.png").is_file()
    assert cli.main(["reproduce", "table3", "--out", str(tmp_path), "--param", "bogus=1"]) == 2
    assert "flock-opt: error:" in capsys.readouterr().err


def test_report_table_has_one_well_formed_row_per_number(out: Path) -> None:
    from optimizers.experiments.reproduce import report

    md = report.markdown(out)
    lines = md.strip().splitlines()
    assert lines[0].startswith("| quantity | paper | ours |")
    body = lines[2:]
    assert len(body) >= 25
    for line in body:
        assert line.count(" | ") == 5, line  # six cells, no stray pipe inside a cell
    for needle in (
        "Table 3 Crowded",
        "J3 sweep",
        "GA run 1",
        "Optimal metric",
        "Topological",
        "Gamma(r) metric",
        "Border bias",
    ):
        assert needle in md, needle


def test_report_update_rewrites_only_the_marked_tables(out: Path, tmp_path: Path) -> None:
    from optimizers.experiments.reproduce import report

    doc = tmp_path / "doc.md"
    doc.write_text(
        "intro\n<!-- results-table:begin -->\nold\n<!-- results-table:end -->\nmiddle\n"
        "<!-- timings:begin -->\nold\n<!-- timings:end -->\n"
        "<!-- readings-table:begin -->\nold\n<!-- readings-table:end -->\n"
        "<!-- topological-ga:begin -->\nold\n<!-- topological-ga:end -->\nend\n"
    )
    report.update(doc, out)
    text = doc.read_text()
    assert "old" not in text and text.startswith("intro\n") and text.endswith("end\n")
    assert "| quantity | paper | ours |" in text and "Aspect ratio" in text
    assert "| table3 |" in text and "| sum |" in text
    assert "| quantity | paper | SPEC reading | paper reading | verdict |" in text
    assert "| topological_ga.json | ga | 0 |" in text
    report.update(doc, out)  # idempotent
    assert doc.read_text() == text
    with pytest.raises(ValueError, match="markers"):
        report.splice("no markers", "timings", "x")


def test_report_stems_are_the_target_files() -> None:
    import importlib

    from optimizers.experiments.reproduce import report

    files = tuple(dict.fromkeys(importlib.import_module(m).FILE for m in ALL_TARGETS.values()))
    assert report.STEMS == files
    for name, module in ALL_TARGETS.items():
        assert report.STEMS_BY_TARGET[name] == importlib.import_module(module).FILE


def test_env_kwargs_reach_the_models_that_accept_them(tmp_path: Path) -> None:
    s = common.Settings(out=tmp_path, env_kwargs={"n_c": 5, "R_over_R0": 2.0, "eta": 1.5})
    assert s.model_kwargs("topological") == {"n_c": 5, "eta": 1.5}
    assert s.model_kwargs("metric") == {"R_over_R0": 2.0, "eta": 1.5}
    assert common.model_params("topological", s).n_c == 5
    assert common.model_params("metric", s).R == pytest.approx(2.0 * 1.09)
    assert s.stem("table3") == "table3__R_over_R0-2.0_eta-1.5_n_c-5"
    assert common.Settings(out=tmp_path).stem("table3") == "table3"
    assert common.Settings(out=tmp_path, tag="s1").stem("ga") == "ga__s1"
    with pytest.raises(ValueError, match="no_such_field"):
        common.Settings(out=tmp_path, env_kwargs={"no_such_field": 1})
    with pytest.raises(ValueError, match="n_c"):  # a value no model accepts
        common.Settings(out=tmp_path, env_kwargs={"n_c": 0})
    with pytest.raises(ValueError, match="border"):
        common.Settings(out=tmp_path, borders=("none", "nope"))


def test_borders_are_measured_on_the_same_runs(tmp_path: Path) -> None:
    from flock_env.observation import run_observation

    s = common.Settings(
        out=tmp_path, trials=3, params={"n_agents": 20, "n_samples": 3}, progress=False
    )
    p = common.model_params("metric", s)
    seeds = common.experiment_seeds(0, "borders", 3)
    J = (0.19, 0.895, 1.0)
    both = common.observe(p, J, seeds, s, n_max=4, borders=("sphere", "none"))
    alone = common.observe(p, J, seeds, s, n_max=4, borders=("none",))
    np.testing.assert_array_equal(both.by_border["none"].gamma, alone.gamma)
    np.testing.assert_array_equal(both.X, alone.X)
    # The observation loop is the env's: the same numbers as run_observation.
    for b in ("none", "sphere"):
        o = run_observation(p, J, 3, None, n_max=4, border=b, state=common.trial_states(p, seeds))
        np.testing.assert_array_equal(both.by_border[b].gamma, o.gamma)
        np.testing.assert_array_equal(both.collided, o.collided)
        np.testing.assert_array_equal(both.collision_frame, o.collision_frame)


def test_reproduce_prints_its_table_and_names_the_reading(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    args = ["table3", "--out", str(tmp_path), *TINY, "--env-kwarg", "eta=1.5"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "| [eta-1.5] Table 3 Crowded" in printed
    data = json.loads((tmp_path / "table3__eta-1.5.json").read_text())
    assert data["params"]["eta"] == 1.5
    assert set(data["crowded"]["borders"]) == set(common.DEFAULT_BORDERS)
    assert (tmp_path / "table3__eta-1.5_angular_maps.png").is_file()
    assert not (tmp_path / "table3.json").exists()


def test_separation_direction_is_read_from_the_kernel() -> None:
    from flock_env.params import TopologicalParams
    from optimizers.experiments.reproduce.mechanism import separation_directions

    p = TopologicalParams(n_agents=3, n_c=1)
    X = np.array([[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [10.0, 0.0, 0.0]]])
    V = np.tile([0.0, 0.05, 0.0], (1, 3, 1))
    u = separation_directions(X, V, np.full((1, 3), 0.73), p)
    # Agent 0's nearest (agent 1) is inside R_1 = 0.73 m: pushed away from it.
    np.testing.assert_allclose(u[0, 0], [-1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(u[0, 1], [1.0, 0.0, 0.0], atol=1e-12)
    # Agent 2's nearest is 9.9 m away: no separation.
    np.testing.assert_array_equal(u[0, 2], 0.0)


@pytest.mark.parametrize(
    ("vj", "xj", "expected"),
    [
        ((-1.0, 0.0, 0.0), (0.1, 0.0, 0.0), "head-on"),
        ((0.0, 1.0, 0.0), (0.1, 0.0, 0.0), "oblique"),
        ((1.0, 0.05, 0.0), (0.1, 0.0, 0.0), "overtaking"),
        ((1.0, 0.05, 0.0), (0.0, 0.1, 0.0), "side-by-side"),
    ],
)
def test_contact_geometry_classes(vj: tuple, xj: tuple, expected: str) -> None:
    from optimizers.experiments.reproduce.mechanism import _classify

    got = _classify(np.zeros(3), np.array(xj), np.array([1.0, 0.0, 0.0]), np.array(vj))
    assert got == expected


def test_readings_table_gives_a_verdict_per_row(out: Path, tmp_path: Path) -> None:

    from optimizers.experiments.reproduce import report

    d = json.loads((out / "table3.json").read_text())
    d["crowded"].update(fc=1.0, trials=1000)  # agrees with the paper's 100%
    (tmp_path / "table3.json").write_text(json.dumps(d))
    d["crowded"]["fc"] = 0.5  # a paper-reading file that disagrees
    (tmp_path / "table3__reading-paper.json").write_text(json.dumps(d))
    rows = report.readings_rows(tmp_path)
    fc = next(r for r in rows if r[0] == "Table 3 Crowded: FC [95% CI]")
    assert len(fc) == 5 and fc[-1] == "agrees: SPEC"
    assert all(r[-1] for r in rows)
    assert report.rate_agrees(0.0, 1000, 0.0) and not report.rate_agrees(0.0, 1000, 0.1793)
    assert report.gamma_agrees(0.799, 0.001, 0.03, 0.797)
    assert not report.gamma_agrees(0.85, 0.001, 0.03, 0.797)


def _tiny_settings(out: Path, **kw: object) -> common.Settings:
    return common.Settings(
        out=out,
        trials=4,
        side_trials=3,
        params={"n_agents": 30, "n_samples": 3},
        n_max=5,
        ga_trials=2,
        progress=False,
        borders=("none", "sphere_only"),
        **kw,  # type: ignore[arg-type]
    )


def test_sample_time_events_are_those_of_the_samples_reading(tmp_path: Path) -> None:
    # One run judged both ways must give exactly what a run with
    # event_check="samples" counts (the same trajectories), and sample-time
    # events are a subset of the every-frame ones.
    s = _tiny_settings(tmp_path)
    seeds = common.experiment_seeds(0, "test/sample-events", 24)
    J = (0.1, 0.2, 0.3, 0.05)
    kw = {"reading": "collision-free", "initial_spacing": "uniform"}
    p_every = common.model_params("topological", s, **kw, event_check="every-frame")
    p_samples = common.model_params("topological", s, **kw, event_check="samples")
    both = common.observe(p_every, J, seeds, s, n_max=2, sample_events=True)
    alone = common.observe(p_samples, J, seeds, s, n_max=2)
    np.testing.assert_array_equal(both.collided_at_samples, alone.collided)
    np.testing.assert_array_equal(both.broke_up_at_samples, alone.broke_up)
    np.testing.assert_array_equal(both.gamma, alone.gamma)
    assert not (both.collided_at_samples & ~both.collided).any()
    assert both.collided.any()  # uniform starts of 30 agents: some pair starts too close
    assert common.observe(p_every, J, seeds[:2], s, n_max=2).collided_at_samples is None


def _fake_ga_file(out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    run = {"optimizer": "ga", "seed": 0, "episodes": 12, "x": [0.06, 0.94, 1.0, 0.28]}
    run["J"] = common.scaled(run["x"])
    path = out / "topological_ga.json"
    path.write_text(json.dumps({"reading": {"reading": "collision-free"}, "runs": [run]}))
    return path


def test_topological_optima_measures_every_ga_run_under_four_readings(tmp_path: Path) -> None:
    from optimizers.experiments.reproduce import topological_optima

    _fake_ga_file(tmp_path)
    data = topological_optima.run(_tiny_settings(tmp_path))
    assert [o["seed"] for o in data["optima"]] == [0]
    o = data["optima"][0]
    assert o["starts"]["hard-core"]["trials"] == 4 and o["starts"]["uniform"]["trials"] == 3
    assert set(o["starts"]["hard-core"]["borders"]) == {"none", "sphere_only"}
    assert len(o["starts"]["uniform"]["gamma"]) == 5
    assert [r["reading"] for r in o["readings"]] == [r[0] for r in topological_optima.READINGS]
    for r in o["readings"]:
        every = o["starts"][r["initial_spacing"]]["events"]["every-frame"]
        assert r["fc"]["count"] <= every["fc"]["count"]
        assert r["feasible"] == (r["fc"]["count"] == 0 and r["breakup"]["count"] == 0)
    for name in data["figures"]:
        assert (tmp_path / name).read_bytes()[:8] == PNG_MAGIC
    assert (tmp_path / "topological_optima.json").is_file()


def test_ga_from_runs_only_the_baselines_at_the_files_budget(tmp_path: Path) -> None:
    from optimizers.experiments.reproduce import topological_ga

    path = _fake_ga_file(tmp_path / "in")
    s = _tiny_settings(tmp_path, ga_from=path, baselines=("random",), tag="b")
    data = topological_ga.run(s)
    assert data["runs"] == [] and data["best"] is None
    assert data["ga_from"] == "topological_ga.json" and data["ga_from_seeds"] == [0]
    assert [(b["optimizer"], b["seed"], b["budget"]) for b in data["baselines"]] == [
        ("random", 0, 12)
    ]
    with pytest.raises(ValueError, match="ga_from"):
        _tiny_settings(tmp_path, ga_from=tmp_path / "missing.json")
