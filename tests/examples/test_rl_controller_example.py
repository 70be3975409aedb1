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
    # open-loop: the policy's own recorded J(t), replayed, is the policy itself (the
    # env is deterministic given the weights), so its row must equal the policy's.
    out = tmp_path / "open"
    argv = ["open-loop", "--run", str(tmp_path / "ppo"), "--out", str(out),
            "--switch-at", "0.2", "--switch-at", "0.4"]  # fmt: skip
    assert ex.main(argv) == 0
    rows = json.loads((out / "open_loop.json").read_text())["rows"]
    assert set(rows) == {"J*", "policy (closed loop)", "schedule: trial-mean J(t)",
                         "other trial's J(t)", "mean J (constant)",
                         "J* until 0.2 s, then alignment only",
                         "J* until 0.4 s, then alignment only"}  # fmt: skip
    with pytest.raises(SystemExit, match="switch-at"):
        ex.main([*argv[:5], "--switch-at", "9"])
    assert rows["policy (closed loop)"]["gamma"] == pytest.approx(rec["rows"]["ppo"]["gamma"])
    assert len(rows["mean J (constant)"]["J"]) == 3


def test_replaying_a_recorded_policy_gives_the_same_flight() -> None:
    """The replay controller reproduces a flight from its recorded weights, step by step."""
    import numpy as np

    spec = importlib.util.spec_from_file_location("rl_controller", EXAMPLES / "rl_controller.py")
    assert spec is not None and spec.loader is not None
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    kw = {"n_agents": 12, "n_samples": 4}
    seeds = [5, 6, 7]
    rng = np.random.default_rng(0)

    def noisy(obs: np.ndarray) -> np.ndarray:
        # float32 values, as a policy gives: the recorded actions (float32) are exact.
        return rng.uniform(0.2, 0.9, size=(obs.shape[0], 3)).astype(np.float32)

    first = ex.fly("Flock-Metric-v0", seeds, noisy, kw, record=True)
    again = ex.fly("Flock-Metric-v0", seeds, ex.replay_controller(first.actions), kw)
    np.testing.assert_array_equal(again.gamma, first.gamma)
    rolled = ex.fly("Flock-Metric-v0", seeds,
                    ex.replay_controller(np.roll(first.actions, -1, axis=1)), kw)  # fmt: skip
    assert not np.array_equal(rolled.gamma, first.gamma)
    # The two-phase protocol: J before the switch step, alignment only from it on.
    acts = ex.two_phase((0.2, 0.5, 0.9), 4, 1, 3)
    np.testing.assert_array_equal(acts[0], np.tile((0.2, 0.5, 0.9), (3, 1)))
    np.testing.assert_array_equal(acts[1:], np.broadcast_to(ex.ALIGN_ONLY, (3, 3, 3)))
