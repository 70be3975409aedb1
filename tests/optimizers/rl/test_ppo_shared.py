"""ppo-shared: PPO with the shared policy trains on the per-agent env and runs from the CLI."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")

from optimizers.rl.ppo_shared import SharedPolicyPPO
from optimizers.rl.shared_policy import SharedAgentPolicy

K = 3


def test_ppo_shared_trains_on_the_per_agent_env(tmp_path) -> None:
    from optimizers.common.registry import get_optimizer_class
    from optimizers.objective import FlockObjective
    from optimizers.runs.rundir import RunDir

    assert get_optimizer_class("ppo-shared") is SharedPolicyPPO
    obj = FlockObjective("Flock-Metric-PerAgent-v0", trials=1, n_agents=12, n_samples=4)
    opt = SharedPolicyPPO(obj.dim, obj.lower, obj.upper, 0, n_envs=1, eval_episodes=1,
                          checkpoint_episodes=2, net_arch=[8],
                          algo_kwargs={"n_steps": 8, "batch_size": 8, "n_epochs": 2},
                          policy_kwargs={"action_bias_init": [0.2, 0.9, 1.0]})  # fmt: skip
    run = opt.train(obj, 4, rundir=RunDir(tmp_path))
    # (4 - 1 evaluation episode) x 4 steps = 12 steps, in whole rollouts of 8: 8 steps.
    assert run.x.shape == (12 * K,) and run.timesteps == 8 and run.episodes == 3
    assert (tmp_path / "model.zip").stat().st_size > 0
    from stable_baselines3 import PPO

    model = PPO.load(str(tmp_path / "model.zip"), device="cpu")
    assert isinstance(model.policy, SharedAgentPolicy)
    assert model.policy.action_bias_init == [0.2, 0.9, 1.0]
    # The shared-J env has no agent rows: refused with a clear message.
    shared = FlockObjective("Flock-Metric-v0", trials=1, n_agents=12, n_samples=4)
    bad = SharedPolicyPPO(shared.dim, shared.lower, shared.upper, 0, n_envs=1)
    with pytest.raises(ValueError, match="per-agent env"):
        bad.train(shared, 8)


def test_ppo_shared_is_reachable_from_the_cli(tmp_path) -> None:
    import json

    from optimizers.cli import main

    argv = ["optimize", "--optimizer", "ppo-shared", "--env", "Flock-Metric-PerAgent-v0",
            "--budget-episodes", "3", "--trials", "1", "--heldout-trials", "2", "--quiet",
            "--out", str(tmp_path), "--env-kwarg", "n_agents=12", "--env-kwarg", "n_samples=4",
            "--hp", "n_envs=1", "--hp", "eval_episodes=1",
            "--hp", 'algo_kwargs={"n_steps": 8, "batch_size": 8, "n_epochs": 1}']  # fmt: skip
    assert main(argv) == 0
    res = json.loads((tmp_path / "result.json").read_text())
    assert res["optimizer"] == "ppo-shared" and len(res["x"]) == 12 * K
    assert res["heldout"]["trials"] == 2
