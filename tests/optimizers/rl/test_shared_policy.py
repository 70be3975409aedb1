"""The parameter-shared SB3 policy: permutation equivariance, independence of N, its checks."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import gymnasium as gym
import torch as th

from optimizers.rl.shared_policy import SharedAgentPolicy, agent_action_means

F, K = 17, 3


def _policy(n: int, **kw) -> SharedAgentPolicy:
    obs = gym.spaces.Box(-5.0, 5.0, (n, F), np.float32)
    act = gym.spaces.Box(0.0, 1.0, (n, K), np.float32)
    th.manual_seed(0)
    p = SharedAgentPolicy(obs, act, lambda _: 3e-4, net_arch=[16, 16], **kw)
    # Larger output weights than SB3's 0.01 gain, so that a broken equivariance shows.
    with th.no_grad():
        p.action_net.linear.weight.normal_()
    return p


def _mean(p: SharedAgentPolicy, obs: th.Tensor) -> th.Tensor:
    # SB3 reuses one distribution object: read the mean before the next call.
    return p.get_distribution(obs).distribution.mean.detach().clone()


def test_permuting_agents_permutes_actions() -> None:
    n, B = 9, 4
    p = _policy(n)
    g = th.Generator().manual_seed(1)
    obs = th.randn(B, n, F, generator=g)
    perm = th.randperm(n, generator=g)
    assert not th.equal(perm, th.arange(n))
    m = _mean(p, obs).reshape(B, n, K)
    m_perm = _mean(p, obs[:, perm]).reshape(B, n, K)
    assert th.allclose(m_perm, m[:, perm], atol=1e-6)
    # The agents' actions differ (the test could fail), yet permute exactly.
    assert m.std(dim=1).min() > 1e-3
    # Deterministic actions through SB3's public predict, too.
    a, _ = p.predict(obs[0].numpy(), deterministic=True)
    a_perm, _ = p.predict(obs[0, perm].numpy(), deterministic=True)
    assert a.shape == (n, K)
    np.testing.assert_allclose(a_perm, a[perm.numpy()], atol=1e-6)


def test_log_prob_and_entropy_equivariant_value_invariant() -> None:
    n, B = 6, 3
    p = _policy(n)
    g = th.Generator().manual_seed(2)
    obs = th.randn(B, n, F, generator=g)
    act = th.rand(B, n, K, generator=g)
    perm = th.randperm(n, generator=g)
    v, lp, ent = p.evaluate_actions(obs, act.reshape(B, -1))
    v2, lp2, ent2 = p.evaluate_actions(obs[:, perm], act[:, perm].reshape(B, -1))
    assert th.allclose(v, v2, atol=1e-6) and th.allclose(lp, lp2, atol=1e-5)
    assert th.allclose(ent, ent2)
    assert lp.shape == (B,) and v.shape == (B, 1)


def test_parameters_do_not_depend_on_n() -> None:
    small, large = _policy(5), _policy(40)
    shapes = [tuple(q.shape) for q in small.parameters()]
    assert shapes == [tuple(q.shape) for q in large.parameters()]
    assert tuple(small.log_std.shape) == (K,)
    # A policy built for 5 agents acts on 40 with the same per-agent map.
    obs = np.random.default_rng(3).normal(size=(2, 40, F)).astype(np.float32)
    large.load_state_dict(small.state_dict())
    a5 = agent_action_means(small, obs)
    with th.no_grad():
        a40 = large.get_distribution(th.as_tensor(obs)).distribution.mean.reshape(2, 40, K)
    np.testing.assert_allclose(a5, a40.numpy(), atol=1e-6)
    np.testing.assert_allclose(agent_action_means(small, obs[0, :7]), a5[0, :7], atol=1e-6)


def test_initial_mean_is_the_bias() -> None:
    obs = gym.spaces.Box(-5.0, 5.0, (4, F), np.float32)
    act = gym.spaces.Box(0.0, 1.0, (4, K), np.float32)
    p = SharedAgentPolicy(obs, act, lambda _: 3e-4, action_bias_init=[0.2, 0.9, 1.0])
    m = agent_action_means(p, np.zeros((4, F), np.float32))
    np.testing.assert_allclose(m, np.tile([0.2, 0.9, 1.0], (4, 1)), atol=0.05)
    assert p.log_std.detach().numpy() == pytest.approx([-1.0] * K)


@pytest.mark.parametrize(
    ("obs_shape", "act_shape", "kw", "message"),
    [
        ((4 * F,), (4, K), {}, "(N, F)"),
        ((4, F), (12,), {}, "(N, K)"),
        ((4, F), (5, K), {}, "one row per agent"),
        ((4, F), (4, K), {"use_sde": True}, "gSDE"),
    ],
)
def test_bad_spaces_raise(obs_shape, act_shape, kw, message) -> None:
    obs = gym.spaces.Box(-1.0, 1.0, obs_shape, np.float32)
    act = gym.spaces.Box(0.0, 1.0, act_shape, np.float32)
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        SharedAgentPolicy(obs, act, lambda _: 3e-4, **kw)
