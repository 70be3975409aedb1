"""optimizers.rl.controller: held-out flights, the SB3 env adapter, training and resume."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import gymnasium as gym

import flock_env  # noqa: F401
from optimizers.objective import FlockObjective
from optimizers.rl.controller import (
    HELDOUT_SEED,
    J_STAR,
    ControllerConfig,
    fly,
    heldout_trial_seeds,
    paired_test,
    train_controller,
)
from optimizers.rl.controller import train as train_mod
from optimizers.rl.controller.heldout import constant_controller
from optimizers.rl.controller.vecenv import AgentPooledVecNormalize, FlockSB3VecEnv

SMALL = {"n_agents": 12, "n_samples": 4}
EXAMPLES = Path(__file__).resolve().parents[3] / "examples"


def test_j_star_and_seeds_are_those_of_the_field_comparison() -> None:
    spec = importlib.util.spec_from_file_location("fp", EXAMPLES / "benchmark_field_pays.py")
    assert spec is not None and spec.loader is not None
    fp = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fp)
    assert tuple(fp.J_STAR) == J_STAR and fp.HELDOUT_SEED == HELDOUT_SEED
    from optimizers.evaluation.heldout import heldout_seeds

    assert heldout_trial_seeds(5) == heldout_seeds(fp.HELDOUT_SEED, 5)


def test_constant_flight_equals_the_objective_trial_by_trial() -> None:
    seeds = heldout_trial_seeds(6)
    fl = fly("Flock-Metric-v0", seeds, constant_controller(J_STAR), SMALL)
    res = FlockObjective("Flock-Metric-v0", trials=6, **SMALL).evaluate(np.array([J_STAR]), seeds)
    assert fl.seeds == tuple(seeds)
    np.testing.assert_allclose(fl.gamma[:, 0], res[0].gammas, rtol=0, atol=1e-12)
    assert tuple(fl.collided.tolist()) == res[0].collided
    assert tuple(fl.broke_up.tolist()) == res[0].broke_up


def test_the_controller_sets_the_env_weights_every_step() -> None:
    """J(t) from the observation is what the env flies: replaying it in a single env agrees."""

    def ctl(obs: np.ndarray) -> np.ndarray:  # J depends on the elapsed time and on gamma_t
        t, g = obs[:, 11:12], obs[:, 0:1]
        return np.concatenate([0.1 + 0.5 * t, 0.9 - 0.4 * t, 0.5 + 0.4 * g], axis=1)

    seeds = heldout_trial_seeds(3)
    fl = fly("Flock-Metric-v0", seeds, ctl, SMALL, record=True)
    assert fl.actions is not None and fl.gamma_t is not None
    assert fl.actions.shape == (4, 3, 3)
    assert np.all(np.ptp(fl.actions[:, :, 0], axis=0) > 0.1)  # J1 changed within each trial
    env = gym.make("Flock-Metric-v0", check_collision=False, check_breakup=False, **SMALL)
    for m, s in enumerate(seeds):
        env.reset(seed=s)
        for t in range(4):
            obs, r, *_ = env.step(fl.actions[t, m])
            np.testing.assert_allclose(obs[12:15], fl.actions[t, m], atol=1e-6)  # last action
            assert r == pytest.approx(fl.gamma_t[t, m], abs=1e-12)
    const = fly("Flock-Metric-v0", seeds, constant_controller(fl.actions[0, 0]), SMALL)
    assert not np.allclose(const.gamma, fl.gamma)


def test_paired_test_needs_the_same_seeds_and_sees_a_difference() -> None:
    a = fly("Flock-Metric-v0", heldout_trial_seeds(4), constant_controller(J_STAR), SMALL)
    b = fly("Flock-Metric-v0", heldout_trial_seeds(4), constant_controller((0.9, 0.2, 0.3)), SMALL)
    assert paired_test(a, a)["diff"] == 0.0
    t = paired_test(b, a)
    assert t["diff"] == pytest.approx(float(np.mean(b.gamma[:, 0] - a.gamma[:, 0])))
    c = fly("Flock-Metric-v0", [1, 2, 3, 4], constant_controller(J_STAR), SMALL)
    with pytest.raises(ValueError, match="same trial seeds"):
        paired_test(c, a)


def test_sb3_adapter_resets_finished_flocks_in_the_same_step() -> None:
    venv = FlockSB3VecEnv("Flock-Metric-v0", 2, seed=7, env_kwargs=SMALL)
    ref = gym.make_vec("Flock-Metric-v0", num_envs=2, vectorization_mode="vector_entry_point",
                       **SMALL)  # fmt: skip
    obs = venv.reset()
    ref_obs, _ = ref.reset(seed=7)
    np.testing.assert_array_equal(obs, ref_obs)
    a = np.tile(np.asarray(J_STAR), (2, 1))
    for _ in range(4):
        obs, rew, done, infos = venv.step(a)
        ref_obs, ref_rew, term, trunc, _ = ref.step(a)
        np.testing.assert_allclose(rew, ref_rew, atol=1e-6)
        np.testing.assert_array_equal(done, term | trunc)
    assert done.all()  # truncated after n_samples = 4 steps (no event with J*)
    for k in range(2):
        np.testing.assert_array_equal(infos[k]["terminal_observation"], ref_obs[k])
        assert infos[k]["TimeLimit.truncated"] is False
        assert infos[k]["episode"]["l"] == 4
    assert np.all(obs[:, 11] == 0.0) and np.all(obs[:, 12:] == 0.0)  # fresh episodes
    stats = venv.pop_episodes()
    assert len(stats) == 2 and venv.pop_episodes() == []
    venv.close()


def test_pooled_normalisation_keeps_the_shared_policy_equivariant() -> None:
    venv = FlockSB3VecEnv("Flock-Metric-PerAgent-v0", 2, seed=0, env_kwargs=SMALL)
    vn = AgentPooledVecNormalize(venv, norm_obs=True, norm_reward=True)
    vn.reset()
    for _ in range(3):
        vn.step(np.tile(np.asarray(J_STAR), (2, 12, 1)))
    F = venv.observation_space.shape[1]
    assert vn.obs_rms.mean.shape == (F,) and vn.obs_rms.count > 12
    obs = np.random.default_rng(0).normal(size=(2, 12, F)).astype(np.float32)
    perm = np.random.default_rng(1).permutation(12)
    np.testing.assert_allclose(vn.normalize_obs(obs[:, perm]), vn.normalize_obs(obs)[:, perm])
    vn.close()


def _cfg(tmp_path: Path, algo: str, total: int, **kw: object) -> ControllerConfig:
    return ControllerConfig(algo=algo, total_steps=total, eval_every=320, out=tmp_path / algo,
                            n_envs=2, heldout_trials=3, env_kwargs=SMALL, **kw)  # type: ignore[arg-type]  # fmt: skip


@pytest.mark.parametrize("algo", ["ppo", "ppo-agent", "sac"])
def test_training_starts_at_j_star_and_evaluates_on_the_heldout_seeds(
    tmp_path: Path, algo: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[tuple[int, ...]] = []
    real = train_mod.fly

    def spy(env_id, seeds, controller, env_kwargs, record=False):  # type: ignore[no-untyped-def]
        seen.append(tuple(seeds))
        return real(env_id, seeds, controller, env_kwargs, record=record)

    monkeypatch.setattr(train_mod, "fly", spy)
    run = train_controller(_cfg(tmp_path, algo, 640), resume=False)
    assert run.steps == 640 and [r["steps"] for r in run.curve] == [0, 320, 640]
    assert seen and all(s == tuple(heldout_trial_seeds(3)) for s in seen)
    start = [run.curve[0][f"j{k}"] for k in (1, 2, 3)]
    np.testing.assert_allclose(start, J_STAR, atol=1e-5)  # the untrained policy flies J*
    ref = fly(run.config.env_id, heldout_trial_seeds(3), constant_controller(J_STAR), SMALL)
    assert run.curve[0]["gamma"] == pytest.approx(ref.summary()["gamma"], abs=1e-5)
    for name in ("checkpoint.zip", "vecnormalize.pkl", "state.json", "curve.csv", "model.zip"):
        assert (run.config.out / name).is_file()


def test_resume_restores_the_saved_state_and_continues(tmp_path: Path) -> None:
    first = train_controller(_cfg(tmp_path, "ppo", 320), resume=False)
    params = {k: v.clone() for k, v in first.model.policy.state_dict().items()}
    rms = first.vecnormalize.obs_rms.mean.copy()
    again = train_controller(_cfg(tmp_path, "ppo", 320), resume=True)  # finished: no training
    assert again.steps == 320
    np.testing.assert_equal(again.curve, first.curve)  # (NaN == NaN here)
    for k, v in again.model.policy.state_dict().items():
        assert bool((v == params[k]).all()), k
    np.testing.assert_array_equal(again.vecnormalize.obs_rms.mean, rms)
    # The same run with a larger budget resumes from the checkpoint of the first.
    longer = train_controller(_cfg(tmp_path, "ppo", 640), resume=True)
    assert longer.steps == 640
    np.testing.assert_equal(longer.curve[:2], first.curve)
    assert len(longer.curve) == 3
    changed = any(not bool((v == params[k]).all())
                  for k, v in longer.model.policy.state_dict().items())  # fmt: skip
    assert changed
    with pytest.raises(ValueError, match="another configuration"):
        train_controller(_cfg(tmp_path, "ppo", 640, seed=3), resume=True)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_the_centre_start_flies_half_of_every_weight(tmp_path: Path, algo: str) -> None:
    """start="centre" (the from-scratch control): the untrained policy flies J = 0.5."""
    run = train_controller(_cfg(tmp_path, algo, 320, start="centre"), resume=False)
    start = [run.curve[0][f"j{k}"] for k in (1, 2, 3)]
    np.testing.assert_allclose(start, 0.5, atol=1e-5)
    ref = fly(run.config.env_id, heldout_trial_seeds(3), constant_controller((0.5, 0.5, 0.5)),
              SMALL)  # fmt: skip
    assert run.curve[0]["gamma"] == pytest.approx(ref.summary()["gamma"], abs=1e-5)
    # A run directory of the other start is not resumed as this one.
    with pytest.raises(ValueError, match="another configuration"):
        train_controller(_cfg(tmp_path, algo, 320), resume=True)


def test_an_unknown_start_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="start must be one of"):
        _cfg(tmp_path, "ppo", 320, start="zero")
