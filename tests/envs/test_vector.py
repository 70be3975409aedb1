"""The native vector env: sub-env k equals the single env seeded s + k; NEXT_STEP autoreset."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import flock_env  # noqa: F401  (registers the ids)
from flock_env.envs import FlockVectorEnv

ATOL = 1e-9
CASE3 = (0.190, 0.895, 1.0)
CROWDED = (1.0, 0.0, 0.0)


def _make_vec(env_id: str, num_envs: int, **kwargs: Any) -> gym.vector.VectorEnv:
    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        **kwargs)  # fmt: skip


def _actions(env_id: str, B: int, n_steps: int, seed: int) -> np.ndarray:
    """(n_steps, B, ...) actions: sub-env 0 crowded (collides, autoresets), others random."""
    single = gym.make(env_id).action_space
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 1, (n_steps, B, *single.shape)).astype(np.float32)
    if single.shape[-1] == 3:
        a[:, 0] = np.asarray(CROWDED, dtype=np.float32)
        if B > 1:
            a[:, 1] = np.asarray(CASE3, dtype=np.float32)
    return a


def _close(a: Any, b: Any, what: str) -> None:
    if isinstance(a, np.ndarray) and a.dtype == np.float32:
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7, err_msg=what)
    elif (isinstance(a, np.ndarray) and a.dtype.kind == "f") or isinstance(a, float):
        np.testing.assert_allclose(a, b, rtol=0, atol=ATOL, err_msg=what)
    else:
        np.testing.assert_array_equal(a, b, err_msg=what)


@pytest.mark.parametrize(
    "env_id", ["Flock-Metric-v0", "Flock-Topological-v0", "Flock-Metric-PerAgent-v0"]
)
def test_sub_env_k_equals_single_env_seeded_s_plus_k(env_id: str) -> None:
    B, seed, n_steps = 3, 40, 7
    actions = _actions(env_id, B, n_steps, seed=1)
    venv = _make_vec(env_id, B)
    singles = [gym.make(env_id) for _ in range(B)]
    obs, infos = venv.reset(seed=seed)
    ends = np.zeros(B, dtype=bool)
    for k, env in enumerate(singles):
        o, info = env.reset(seed=seed + k)
        _close(obs[k], o, f"reset obs {k}")
        for key, value in info.items():
            _close(infos[key][k], value, f"reset info {key} {k}")
    n_autoresets = 0
    for t in range(n_steps):
        obs, rewards, terms, truncs, infos = venv.step(actions[t])
        for k, env in enumerate(singles):
            if ends[k]:  # NEXT_STEP: this step is the sub-env's reset
                o, info = env.reset()
                r, te, tr = 0.0, False, False
                n_autoresets += 1
            else:
                o, r, te, tr, info = env.step(actions[t, k])
            where = f"step {t} sub-env {k}"
            _close(obs[k], o, f"obs {where}")
            _close(rewards[k], r, f"reward {where}")
            assert (terms[k], truncs[k]) == (te, tr), where
            for key, value in info.items():
                _close(infos[key][k], value, f"info {key} {where}")
                assert infos[f"_{key}"][k]
            np.testing.assert_allclose(
                venv.unwrapped._core.X[k], env.unwrapped.positions, rtol=0, atol=ATOL
            )
            np.testing.assert_allclose(
                venv.unwrapped._core.V[k], env.unwrapped.velocities, rtol=0, atol=ATOL
            )
        ends = terms | truncs
    if env_id.startswith("Flock-Metric"):
        assert n_autoresets >= 1  # the crowded sub-env collided and was reset


def test_infos_match_sync_vector_env() -> None:
    """Same keys, masks, dtypes and values as gymnasium's SyncVectorEnv of single envs."""
    env_id, B = "Flock-Metric-v0", 2
    native = _make_vec(env_id, B)
    sync = gym.make_vec(env_id, num_envs=B, vectorization_mode="sync")
    assert native.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    out_n = native.reset(seed=9)
    out_s = sync.reset(seed=9)
    actions = _actions(env_id, B, 4, seed=2)
    for t in range(len(actions) + 1):
        for a, b in zip(out_n, out_s, strict=True):
            if isinstance(a, dict):
                assert a.keys() == b.keys()
                for key in a:
                    assert a[key].dtype == b[key].dtype, key
                    _close(a[key], b[key], f"{key} at {t}")
            else:
                assert a.dtype == b.dtype
                _close(a, b, f"output at {t}")
        if t < len(actions):
            out_n = native.step(actions[t])
            out_s = sync.step(actions[t])


def test_results_do_not_depend_on_the_batch_size() -> None:
    one = _make_vec("Flock-Topological-v0", 1)
    four = _make_vec("Flock-Topological-v0", 4)
    one.reset(seed=[7])
    four.reset(seed=[7, 1, 2, 3])
    J = np.array([0.3, 0.9, 0.5, 0.2], dtype=np.float32)
    for _ in range(3):
        o1, r1, *_ = one.step(J[None])
        o4, r4, *_ = four.step(np.tile(J, (4, 1)))
        _close(o1[0], o4[0], "obs")
        _close(r1[0], r4[0], "reward")


def test_next_step_autoreset_ignores_the_action_of_a_resetting_sub_env() -> None:
    venv = _make_vec("Flock-Metric-v0", 2)
    venv.reset(seed=0)
    A = np.array([CROWDED, CASE3], dtype=np.float32)
    for _ in range(80):
        _, rewards, terms, truncs, _ = venv.step(A)
        if terms[0]:
            break
    assert terms[0] and rewards[0] == -80.0 and not terms[1]
    # Sub-env 0 resets now: its (invalid) action is ignored, sub-env 1 steps on.
    steps_before = venv.unwrapped._core.steps.copy()
    A_bad = A.copy()
    A_bad[0] = np.nan
    obs, rewards, terms, truncs, infos = venv.step(A_bad)
    assert rewards[0] == 0.0 and not terms[0] and not truncs[0]
    assert venv.unwrapped._core.steps.tolist() == [0, steps_before[1] + 1]
    assert obs[0][11] == 0.0 and np.all(obs[0][12:] == 0.0)  # fresh clock, no last action
    assert not infos["collided"][0] and infos["dropped"][0].sum() == 0
    # A NaN in a stepping sub-env's row is an error.
    with pytest.raises(ValueError, match="NaN"):
        venv.step(A_bad)


def test_truncation_by_max_episode_steps_and_then_autoreset() -> None:
    venv = _make_vec("Flock-Metric-v0", 2, max_episode_steps=3)
    assert venv.unwrapped.max_episode_steps == 3
    venv.reset(seed=5)
    A = np.array([CASE3, CASE3], dtype=np.float32)
    truncs_seen = [venv.step(A)[3].tolist() for _ in range(4)]
    assert truncs_seen == [[False, False], [False, False], [True, True], [False, False]]
    assert venv.unwrapped._core.steps.tolist() == [0, 0]
    # The registry's 80 and the env's own n_samples both bound an episode.
    assert _make_vec("Flock-Metric-v0", 1, n_samples=20).unwrapped.max_episode_steps == 20


def test_seed_lists_reset_mask_and_heading_options() -> None:
    venv = _make_vec("Flock-Metric-v0", 3)
    obs_a, _ = venv.reset(seed=[3, None, 5])
    obs_b, _ = venv.reset(seed=[3, 4, 5])
    _close(obs_a[0], obs_b[0], "seed 3")
    single = gym.make("Flock-Metric-v0")
    o, _ = single.reset(seed=4)
    _close(obs_b[1], o, "seed 4")
    with pytest.raises(ValueError, match="num_envs"):
        venv.reset(seed=[1, 2])
    venv.step(np.tile(np.float32(CASE3), (3, 1)))
    X_before = venv.unwrapped._core.X.copy()
    mask = np.array([False, True, False])
    heading = np.array([[1.0, 0, 0], [0, 0, -2.0], [0, 1.0, 0]])
    obs, infos = venv.reset(seed=11, options={"reset_mask": mask, "heading": heading})
    core = venv.unwrapped._core
    assert core.steps.tolist() == [1, 0, 1]
    assert infos["_gamma"].tolist() == mask.tolist()
    np.testing.assert_array_equal(core.X[[0, 2]], X_before[[0, 2]])
    V1 = core.V[1] / np.linalg.norm(core.V[1], axis=1, keepdims=True)
    np.testing.assert_allclose(V1, np.tile([0.0, 0.0, -1.0], (100, 1)), atol=1e-12)
    o, _ = single.reset(seed=12, options={"heading": (0, 0, -1)})  # seed 11 + 1
    _close(obs[1], o, "masked reset of sub-env 1")
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.zeros(3, dtype=bool)})


def test_vector_bad_actions_and_arguments() -> None:
    venv = _make_vec("Flock-Topological-v0", 2)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 4)))
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 4\)"):
        venv.step(np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"sub-env\(s\) \[0\] contain NaN or inf"):
        venv.step(np.array([[0.1, 0.2, 0.3, np.inf], [0.1, 0.2, 0.3, 0.4]]))
    with pytest.raises(ValueError, match="num_envs"):
        FlockVectorEnv(0)
    with pytest.raises(TypeError, match="bogus"):
        FlockVectorEnv(2, bogus=1)


def test_each_vector_step_is_one_simulate_and_one_measurement(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The batch is simulated and measured as one call on every path, autoreset included.

    A step without resets is one `simulate_measured` call (frames and measurement
    in one compiled call); a step with an autoreset one `simulate` of the stepping
    sub-envs and one `snapshot` of all B.
    """
    from flock_env import measures, observation

    calls: dict[str, list[int]] = {"simulate": [], "fused": [], "snapshot": []}
    real_simulate, real_snapshot = observation.simulate, measures.snapshot
    real_fused = observation.simulate_measured

    def simulate(X: np.ndarray, *args: Any, **kwargs: Any) -> Any:
        calls["simulate"].append(len(X))
        return real_simulate(X, *args, **kwargs)

    def fused(X: np.ndarray, *args: Any, **kwargs: Any) -> Any:
        calls["fused"].append(len(X))
        return real_fused(X, *args, **kwargs)

    def snapshot(X: np.ndarray, *args: Any, **kwargs: Any) -> Any:
        calls["snapshot"].append(len(X))
        return real_snapshot(X, *args, **kwargs)

    monkeypatch.setattr(observation, "simulate", simulate)
    monkeypatch.setattr(observation, "simulate_measured", fused)
    monkeypatch.setattr(measures, "snapshot", snapshot)
    B = 4
    venv = _make_vec("Flock-Metric-v0", B)
    venv.reset(seed=0)
    assert calls == {"simulate": [], "fused": [], "snapshot": [B]}
    A = np.tile(np.float32(CASE3), (B, 1))
    A[0] = CROWDED  # sub-env 0 collides and is autoreset
    resets = plain = 0
    for _ in range(30):
        for v in calls.values():
            v.clear()
        resetting = venv.unwrapped._autoreset.copy()
        venv.step(A)
        r = int(resetting.sum())
        resets += r
        plain += r == 0
        if r:  # one simulate call for the stepping sub-envs, one measurement of all B
            assert calls == {"simulate": [B - r], "fused": [], "snapshot": [B]}
        else:
            assert calls == {"simulate": [], "fused": [B], "snapshot": []}
    assert plain >= 1
    assert resets >= 1
