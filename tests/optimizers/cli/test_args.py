"""The command line's argument types and checks: values parsed, errors on one line."""

from __future__ import annotations

import argparse

import pytest

from optimizers.cli.args import (
    UsageError,
    check_backend,
    int_arg,
    key_values,
    positive,
    weights_arg,
)


def test_key_values_parse_json_or_keep_the_string() -> None:
    got = key_values(["a=3", "b=[1, 2]", "c=true", "d=sobol", "e="], "--hp")
    assert got == {"a": 3, "b": [1, 2], "c": True, "d": "sobol", "e": ""}
    assert key_values(None, "--hp") == {}
    for bad in ("a", "=3", "1x=2"):
        with pytest.raises(UsageError, match="--hp must look like KEY=VALUE"):
            key_values([bad], "--hp")


def test_weights_are_in_the_action_box() -> None:
    assert weights_arg("0.19,0.895,1") == [0.19, 0.895, 1.0]
    for bad in ("0.2,x", "0.2,1.5", "nan,0.1"):
        with pytest.raises(argparse.ArgumentTypeError):
            weights_arg(bad)


def test_integers_and_their_minimum() -> None:
    assert int_arg("12") == 12
    with pytest.raises(argparse.ArgumentTypeError, match=r"'1\.5'"):
        int_arg("1.5")
    positive("--trials", None)
    positive("--seed", 0, 0)
    with pytest.raises(UsageError, match="--trials must be an integer >= 1, got 0"):
        positive("--trials", 0)


def test_ray_address_needs_the_ray_backend() -> None:
    check_backend(argparse.Namespace(backend="ray", ray_address="auto"))
    with pytest.raises(UsageError, match="--backend ray"):
        check_backend(argparse.Namespace(backend="local", ray_address="auto"))
