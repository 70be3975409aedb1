"""FlockObjective: equality with the vector env, common random numbers, feasibility, stats."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from flock_env.envs.registration import register_envs
from optimizers.evaluation.backends import BatchOutcome, BatchTask
from optimizers.evaluation.heldout import evaluate_heldout, heldout_seeds
from optimizers.evaluation.objective import FlockObjective

register_envs()

CASE3 = np.array([0.190, 0.895, 0.999])  # the paper's third GA optimum (collision-free)
TINY = {"n_agents": 20, "n_samples": 5}


def _vector_env_trial(env_id: str, J: np.ndarray, seeds: list[int], T: int, **kw: object) -> dict:
    """Hold J constant in the native vector env for one whole episode per seed."""
    env = gym.make_vec(
        env_id,
        num_envs=len(seeds),
        vectorization_mode="vector_entry_point",
        check_collision=False,  # fly the whole observation, as the objective does
        check_breakup=False,
        **kw,
    )
    env.reset(seed=seeds)
    rewards, coll, brk = [], np.zeros(len(seeds), bool), np.zeros(len(seeds), bool)
    # float64 actions: a float32 action would be a (slightly) different J.
    action = np.tile(J, (len(seeds), 1)).astype(np.float64)
    dropped = None
    for _ in range(T):
        _obs, r, _term, trunc, info = env.step(action)
        rewards.append(r)
        coll |= info["collided"]
        brk |= info["broke_up"]
        dropped = info["dropped"]
    assert trunc.all()
    env.close()
    return {
        "gamma": np.mean(rewards, axis=0),
        "collided": coll,
        "broke_up": brk,
        "dropped": dropped,
    }


@pytest.mark.parametrize(
    ("env_id", "J", "kw"),
    [
        # Table 1's flock of 100 agents, a 2 s observation (the full 8 s: below, slow).
        ("Flock-Metric-v0", CASE3, {"n_samples": 20}),
        ("Flock-Topological-v0", np.array([0.3, 0.9, 0.6, 0.2]), TINY),
        pytest.param("Flock-Metric-v0", CASE3, {}, marks=pytest.mark.slow),
    ],
)
def test_trial_equals_vector_env_with_constant_J(env_id, J, kw):
    seeds = [7, 1234]
    # make_vec with seed=[s0, s1] gives sub-env k the seed s_k; the objective's
    # trial t uses seeds[t]: they must be the same flock, step for step.
    obj = FlockObjective(env_id, trials=2, **kw)
    ref = _vector_env_trial(env_id, J, seeds, obj.params.n_samples, **kw)
    assert ref["dropped"].sum() == 0  # with a dropped sample the env fills, we nanmean
    (res,) = obj.evaluate(J[None], seeds)
    np.testing.assert_allclose(res.gammas, ref["gamma"], rtol=1e-12, atol=1e-14)
    assert res.collided == tuple(ref["collided"].tolist())
    assert res.broke_up == tuple(ref["broke_up"].tolist())
    assert res.seeds == tuple(seeds)
    assert res.fitness == pytest.approx(np.mean(ref["gamma"]), rel=1e-12)
    assert obj.episodes == 2


def test_initial_state_is_the_envs_reset_state():
    obj = FlockObjective("Flock-Metric-v0", trials=1, **TINY)
    env = gym.make("Flock-Metric-v0", **TINY)
    for s in (0, 99):
        env.reset(seed=s)
        X, V = obj.initial_states([s])
        np.testing.assert_array_equal(X[0], env.unwrapped.positions)
        np.testing.assert_array_equal(V[0], env.unwrapped.velocities)


def test_batch_composition_and_common_random_numbers():
    obj = FlockObjective("Flock-Metric-v0", trials=2, **TINY)
    seeds = [3, 4]
    other = np.array([0.5, 0.2, 0.7])
    alone = obj.evaluate(CASE3[None], seeds)[0]
    mixed = obj.evaluate(np.stack([other, CASE3, other]), seeds)
    # A candidate's result does not depend on its batch mates or its row.
    assert mixed[1] == alone
    assert mixed[0] == mixed[2]
    assert all(r.seeds == (3, 4) for r in mixed)
    assert obj.episodes == 2 + 6
    assert obj.evaluations == 4
    # Other seeds: other trials.
    assert obj.evaluate(CASE3[None], [5, 6])[0].gammas != alone.gammas


def test_crowded_weights_are_infeasible():
    # Table 3: J = (1, 0, 0) collides in every trial.
    obj = FlockObjective("Flock-Metric-v0", trials=2, **TINY)
    (res,) = obj.evaluate(np.array([[0.999, 0.001, 0.001]]), [1, 2])
    assert any(res.collided)
    assert not res.feasible
    assert np.isfinite(res.fitness)


class _AllDropped:
    """A backend whose every sample is dropped (gamma NaN), to test the 1/3 rule."""

    name = "fake"

    def run(self, task: BatchTask) -> BatchOutcome:
        B = task.n_flocks
        return BatchOutcome(
            gamma=np.full((B, task.n_max), np.nan),
            collided=np.zeros(B, bool),
            broke_up=np.zeros(B, bool),
            collision_frame=np.full(B, -1),
            breakup_frame=np.full(B, -1),
            min_nn=np.ones(B),
            dropped=np.full((B, task.n_max), 5),
        )

    def close(self) -> None:
        pass


def test_all_dropped_trial_counts_as_isotropic():
    obj = FlockObjective("Flock-Metric-v0", trials=2, backend=_AllDropped(), **TINY)
    (res,) = obj.evaluate(CASE3[None], [1, 2])
    assert res.gammas == (1 / 3, 1 / 3)
    assert res.fitness == pytest.approx(1 / 3)
    assert res.feasible


def test_bounds_dimension_and_bad_input():
    obj = FlockObjective("Flock-Topological-v0", trials=3, **TINY)
    assert obj.dim == 4 and obj.trials == 3
    np.testing.assert_array_equal(obj.lower, 0.001)
    np.testing.assert_array_equal(obj.upper, 0.999)
    per_agent = FlockObjective("Flock-Metric-PerAgent-v0", **TINY)
    assert per_agent.dim == 20 * 3
    with pytest.raises(ValueError, match="shape"):
        obj.evaluate(np.ones((2, 3)), [1])
    with pytest.raises(ValueError, match="finite"):
        obj.evaluate(np.full((1, 4), np.nan), [1])
    with pytest.raises(ValueError, match="seed"):
        obj.evaluate(np.full((1, 4), 0.5), [-1])
    with pytest.raises(ValueError, match="unknown env id"):
        FlockObjective("Flock-Nope-v0")
    with pytest.raises(TypeError, match="unknown keyword"):
        FlockObjective("Flock-Metric-v0", n_agnets=10)
    with pytest.raises(ValueError, match="trials"):
        FlockObjective("Flock-Metric-v0", trials=0)


def test_per_agent_candidate_with_equal_rows_equals_shared_weights():
    shared = FlockObjective("Flock-Metric-v0", trials=1, **TINY)
    per_agent = FlockObjective("Flock-Metric-PerAgent-v0", trials=1, **TINY)
    a = shared.evaluate(CASE3[None], [8])[0]
    b = per_agent.evaluate(np.tile(CASE3, 20)[None], [8])[0]
    assert a.gammas == b.gammas


def test_evaluate_weights_statistics():
    obj = FlockObjective("Flock-Metric-v0", trials=4, n_max=5, **TINY)
    seeds = [1, 2, 3, 4]
    st = obj.evaluate_weights(CASE3, seeds=seeds)
    assert st.n.tolist() == [1, 2, 3, 4, 5]
    assert st.gamma.shape == st.gamma_sem.shape == st.r3.shape == (5,)
    assert st.gamma_trials.shape == (4, 5)
    # gamma(1) agrees with the objective's fitness on the same seeds.
    assert st.gamma[0] == pytest.approx(obj.evaluate(CASE3[None], seeds)[0].fitness)
    assert np.all(st.gamma_ci_low <= st.gamma) and np.all(st.gamma <= st.gamma_ci_high)
    assert np.all(np.diff(st.r3) > 0)  # farther neighbours: larger R^3(n)
    assert 0.0 <= st.fc <= 1.0 and 0.0 <= st.breakup_rate <= 1.0
    assert st.X.shape == (4, 20, 3)
    d = st.to_dict()
    assert {"gamma", "gamma_sem", "fc", "breakup_rate", "trials", "r3"} <= set(d)


def test_heldout_evaluation_and_seeds():
    obj = FlockObjective("Flock-Metric-v0", trials=2, **TINY)
    search = [11, 12]
    hs = heldout_seeds(5, 3, exclude=search)
    assert len(set(hs)) == 3 and not set(hs) & set(search)
    assert hs == heldout_seeds(5, 3)  # the exclusion only matters on a clash
    assert heldout_seeds(5, 2, exclude=[hs[0]]) == hs[1:3]
    held = evaluate_heldout(obj, CASE3, hs)
    assert held.trials == 3 and held.seeds == tuple(hs)
    assert held.gamma == pytest.approx(np.mean(held.gammas))
    assert held.gamma_sem == pytest.approx(np.std(held.gammas, ddof=1) / np.sqrt(3))


# Crowded (collides), two in between, the paper's optimum and spread (never collides).
MIXED = np.array(
    [[0.999, 0.001, 0.001], [0.6, 0.1, 0.05], [0.4, 0.3, 0.1], CASE3, [0.001, 0.001, 0.999]]
)


def test_stop_at_event_changes_only_what_no_optimiser_reads():
    seeds = [3, 4, 5]
    whole = FlockObjective("Flock-Metric-v0", trials=3, **TINY).evaluate(MIXED, seeds)
    stop_obj = FlockObjective("Flock-Metric-v0", trials=3, stop_at_event=True, **TINY)
    stopped = stop_obj.evaluate(MIXED, seeds)
    assert stop_obj.episodes == MIXED.shape[0] * len(seeds)
    feasible = [w.feasible for w in whole]
    assert any(feasible) and not all(feasible)
    for w, s in zip(whole, stopped, strict=True):
        assert (s.feasible, s.violations, s.episodes, s.seeds) == (
            w.feasible, w.violations, w.episodes, w.seeds
        )  # fmt: skip
        assert [c or b for c, b in zip(s.collided, s.broke_up, strict=True)] == [
            c or b for c, b in zip(w.collided, w.broke_up, strict=True)
        ]
        if w.feasible:
            assert (s.fitness, s.gammas) == (w.fitness, w.gammas)
    # The crowded candidate collides early: its trials stop, so its gammas differ.
    assert stopped[0].gammas != whole[0].gammas
    with pytest.raises(ValueError, match="stop_at_event"):
        FlockObjective("Flock-Metric-v0", stop_at_event=1, **TINY)


@pytest.mark.parametrize("name", ["cmaes", "sa", "random"])
def test_stop_at_event_leaves_a_search_unchanged(name):
    from optimizers import make_optimizer, optimize

    runs = []
    for stop in (False, True):
        obj = FlockObjective("Flock-Metric-v0", trials=2, stop_at_event=stop, **TINY)
        opt = make_optimizer(name, obj.dim, obj.lower, obj.upper, 5)
        runs.append(optimize(opt, obj, 96, 5, heldout_trials=0))
    a, b = runs
    assert any(not e.result.feasible for e in a.history)  # the run met infeasible candidates
    assert [e.x for e in a.history] == [e.x for e in b.history]
    assert [e.result.feasible for e in a.history] == [e.result.feasible for e in b.history]
    assert [e.result.fitness for e in a.history if e.result.feasible] == [
        e.result.fitness for e in b.history if e.result.feasible
    ]
    np.testing.assert_array_equal(a.x, b.x)
