"""The command line's argument types and checks, each error a one-line `UsageError`."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from typing import Any

from optimizers.runs.config import ConfigError

__all__ = ["UsageError", "check_backend", "int_arg", "key_values", "positive", "weights_arg"]


class UsageError(ConfigError):
    """Bad command-line input; `main` prints it on one line and exits with code 2."""


def key_values(items: Sequence[str] | None, what: str) -> dict[str, Any]:
    """Parse ["k=v", ...]; v is JSON (numbers, true/false, null, lists) or a plain string."""
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key.isidentifier():
            raise UsageError(f"{what} must look like KEY=VALUE, got {item!r}")
        try:
            value: Any = json.loads(text)
        except json.JSONDecodeError:
            value = text
        out[key] = value
    return out


def weights_arg(text: str) -> list[float]:
    """Parse "a,b,c[,d]" into floats in [0, 1], the env's action space (argparse type)."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"weights must be comma-separated numbers like 0.19,0.895,1, got {text!r}"
        ) from None
    if not values or not all(math.isfinite(v) and 0.0 <= v <= 1.0 for v in values):
        raise argparse.ArgumentTypeError(
            f"weights must be numbers in [0, 1] (the env's action space; only their "
            f"ratios matter, so divide by the largest), got {text!r}"
        )
    return values


def int_arg(text: str) -> int:
    """An integer (argparse type); the message names the text given."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    return v


def positive(name: str, value: int | None, minimum: int = 1) -> None:
    """An integer flag >= minimum (None: not given), as a one-line UsageError."""
    from optimizers.common.validation import check_int

    if value is not None:
        try:
            check_int(name, value, minimum)
        except ValueError as exc:
            raise UsageError(str(exc)) from None


def check_backend(args: argparse.Namespace) -> None:
    """--ray-address only means something with --backend ray."""
    if getattr(args, "ray_address", None) and args.backend != "ray":
        raise UsageError("--ray-address needs --backend ray")
