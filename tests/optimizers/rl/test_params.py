"""The SB3 searches' hyperparameters: defaults as recorded, checks that name the argument."""

from __future__ import annotations

import pytest

from optimizers.rl.params import SB3Params, SharedPolicyParams


def test_defaults_as_result_json_records_them() -> None:
    assert SB3Params().to_json() == {
        "n_envs": 2,
        "eval_episodes": 4,
        "checkpoint_episodes": 32,
        "learning_rate": 3e-4,
        "net_arch": [64, 64],
        "algo_kwargs": {},
    }
    p = SharedPolicyParams(net_arch=(8,), policy_kwargs={"log_std_init": -2.0})
    assert p.to_json()["net_arch"] == [8] and p.to_json()["policy_kwargs"] == {"log_std_init": -2.0}


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"n_envs": 0}, "n_envs"),
        ({"learning_rate": 0.0}, "learning_rate"),
        ({"net_arch": [64, 0]}, r"net_arch\[i\]"),
        ({"algo_kwargs": [1]}, "algo_kwargs must be a dict"),
    ],
)
def test_bad_values_name_the_argument(kw: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        SB3Params(**kw)


def test_the_shared_policys_arguments_have_one_place() -> None:
    with pytest.raises(ValueError, match="policy_kwargs"):
        SharedPolicyParams(algo_kwargs={"policy_kwargs": {}})
    with pytest.raises(TypeError):
        SB3Params(policy_kwargs={})  # only the shared policy takes them
