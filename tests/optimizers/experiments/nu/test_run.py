"""A tiny end-to-end nu run on the real env: records, prefixes, resume, backends, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from optimizers import FlockObjective, trial_seeds
from optimizers.cli import main
from optimizers.experiments.nu.run import NuConfig, load_samples, run_nu
from optimizers.experiments.nu.sampler import sample_weights
from optimizers.runs import RunDir

TINY = {"n_agents": 20, "n_samples": 5}
CONFIG = NuConfig(samples=24, trials=2, seed=3, block=8, env_kwargs=TINY)


class _Interrupt(Exception):
    pass


def _outputs(out: Path) -> tuple[dict, str, list]:
    """What must not depend on interruptions: the analysis, samples.csv, the history rows."""
    nu = json.loads((out / "nu.json").read_text())
    rows = [
        (r.ask, r.index, r.x.tolist(), r.result) for r in RunDir(out).read_history(repair=False)
    ]
    return nu["analysis"], (out / "samples.csv").read_text(), rows


@pytest.fixture(scope="module")
def whole(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("nu") / "whole"
    run_nu(CONFIG, out, quiet=True, bootstrap=20)
    return out


def test_end_to_end_records_what_the_objective_gives(whole):
    for name in ("config.json", "history.csv", "samples.csv", "nu.json", "phase.png"):
        assert (whole / name).is_file(), name
    s = load_samples(RunDir(whole), CONFIG)
    J = sample_weights(CONFIG.samples, 3, CONFIG.seed, CONFIG.support)
    np.testing.assert_array_equal(s.J, J)
    # Block 1 is FlockObjective.evaluate of its J on trial_seeds(seed, 1, T).
    obj = FlockObjective("Flock-Metric-v0", trials=2, **TINY)
    ref = obj.evaluate(J[8:16], trial_seeds(CONFIG.seed, 1, 2))
    for i, r in enumerate(ref):
        np.testing.assert_array_equal(s.gammas[8 + i], r.gammas)
        np.testing.assert_array_equal(s.collided[8 + i], r.collided)
        assert bool(s.feasible[8 + i]) == r.feasible
    nu = json.loads((whole / "nu.json").read_text())
    assert nu["config"] == CONFIG.to_dict()
    assert nu["analysis"]["feasible"]["count"] == int(s.feasible.sum())


def test_a_prefix_of_the_trials_is_the_shorter_run(tmp_path, whole):
    short = NuConfig(**{**CONFIG.to_dict(), "trials": 1})
    run_nu(short, tmp_path, quiet=True, bootstrap=10, plots=False)
    one = load_samples(RunDir(tmp_path), short)
    two = load_samples(RunDir(whole), CONFIG)
    np.testing.assert_array_equal(one.gammas[:, 0], two.gammas[:, 0])
    np.testing.assert_array_equal(one.collided[:, 0], two.collided[:, 0])


def test_kill_and_resume_gives_the_uninterrupted_outputs(tmp_path, whole):
    out = tmp_path / "run"

    def stop_after_first(k: int) -> None:
        if k == 0:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        run_nu(CONFIG, out, quiet=True, bootstrap=20, after_block=stop_after_first)
    assert len(RunDir(out).read_history()) == 8  # block 0 was recorded, nothing else
    # The partial run can be analysed without simulating.
    part = run_nu(CONFIG, out, quiet=True, bootstrap=20, plots=False, simulate=False)
    assert part.M == 8 and len(RunDir(out).read_history()) == 8
    assert not json.loads((out / "nu.json").read_text())["meta"]["complete"]
    # A kill while writing leaves a torn last line; resume cuts it off.
    with open(out / "history.csv", "a", encoding="utf-8") as fh:
        fh.write("nu,search,1,0,0,,0.5,0.")
    run_nu(CONFIG, out, quiet=True, bootstrap=20)
    assert _outputs(out) == _outputs(whole)
    # Resuming a finished run simulates nothing and changes nothing.
    run_nu(CONFIG, out, quiet=True, bootstrap=20)
    meta = json.loads((out / "nu.json").read_text())["meta"]
    # Two sessions simulated (8 and 16 J of 2 trials); the replay-only one is not logged.
    assert [x["episodes_simulated"] for x in meta["sessions"]] == [16, 32]
    assert meta["complete"] and meta["recorded_samples"] == 24
    assert _outputs(out) == _outputs(whole)


def test_another_config_in_the_same_directory_is_refused(whole):
    with pytest.raises(ValueError, match="another nu run"):
        run_nu(NuConfig(**{**CONFIG.to_dict(), "seed": 4}), whole, quiet=True)


def test_process_backend_gives_the_same_run(tmp_path, whole):
    run_nu(CONFIG, tmp_path, backend="process", workers=2, quiet=True, bootstrap=20, plots=False)
    assert _outputs(tmp_path) == _outputs(whole)


@pytest.mark.slow
def test_ray_backend_gives_the_same_run(tmp_path, whole):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        run_nu(CONFIG, tmp_path, backend="ray", workers=2, quiet=True, bootstrap=20, plots=False)
    finally:
        ray.shutdown()
    assert _outputs(tmp_path) == _outputs(whole)


def test_cli_runs_resumes_and_refuses(tmp_path, capsys):
    out = str(tmp_path / "cli")
    args = ["nu", "--samples", "8", "--trials", "2", "--block", "4", "--out", out]
    tiny = ["--env-kwarg", "n_agents=20", "--env-kwarg", "n_samples=5", "--bootstrap", "10"]
    assert main([*args, *tiny]) == 0
    assert "feasible" in capsys.readouterr().err
    assert main([*args, *tiny]) == 2  # exists, no --resume
    assert "--resume" in capsys.readouterr().err
    assert main(["nu", "--out", out, "--resume", "--trials", "4"]) == 2
    assert "differs" in capsys.readouterr().err
    assert main(["nu", "--out", out, "--resume", "--quiet", "--resolution", "0.2"]) == 0
    nu = json.loads(Path(out, "nu.json").read_text())
    assert list(nu["analysis"]["gamma_c"]) == ["0.2"]
    with pytest.raises(SystemExit) as exc:  # argparse rejects the choice
        main(["nu", "--out", str(tmp_path / "bad"), "--support", "ball"])
    assert exc.value.code == 2
    assert main(["nu", "--out", str(tmp_path / "bad"), "--samples", "0"]) == 2
    assert "samples" in capsys.readouterr().err
