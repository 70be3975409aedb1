"""The options of `flock-opt reproduce` (`configure`) and their parsers."""

from __future__ import annotations

import argparse
import json
from typing import Any

from optimizers.experiments.reproduce.targets import ALL_TARGETS, DEFAULT_OUT

__all__ = ["configure"]


def _key_value(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip().isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        parsed: Any = json.loads(value)
    except json.JSONDecodeError:
        parsed = value
    return key.strip(), parsed


def _names(text: str) -> tuple[str, ...]:
    words = tuple(w.strip() for w in text.split(",") if w.strip())
    return () if words == ("none",) else words


def _borders(text: str) -> tuple[str, ...]:
    words = _names(text)
    if not words:
        raise argparse.ArgumentTypeError(f"expected border names, got {text!r}")
    return words


def _int(low: int) -> Any:
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {v}")
        return v

    return parse


def configure(p: argparse.ArgumentParser) -> None:
    """Add the reproduce options to a parser."""
    p.add_argument("target", choices=[*ALL_TARGETS, "all"], help="what to reproduce")
    p.add_argument(
        "--trials",
        type=_int(2),
        default=1000,
        help="trials per weight vector of the headline numbers (1000, as the paper)",
    )
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output directory ({DEFAULT_OUT})")
    p.add_argument("--json", action="store_true", help="also print the JSON to stdout")
    p.add_argument("--seed", type=_int(0), default=0, help="root seed (0)")
    p.add_argument(
        "--generations",
        type=_int(1),
        default=None,
        help="GA generations G (default: the paper's 25)",
    )
    p.add_argument("--ga-runs", type=_int(1), default=3, help="metric GA runs (3, as the paper)")
    p.add_argument(
        "--ga-trials",
        type=_int(1),
        default=8,
        help="trials per GA fitness evaluation (8, as the paper)",
    )
    p.add_argument(
        "--side-trials",
        type=_int(1),
        default=None,
        help="trials of secondary numbers (default min(trials, 200))",
    )
    p.add_argument(
        "--survey-weights",
        type=_int(1),
        default=48,
        help="random J per reading in the topological feasibility survey (48)",
    )
    p.add_argument("--nmax", type=_int(1), default=25, help="largest neighbour rank n (25)")
    p.add_argument("--batch", type=_int(1), default=128, help="flocks per simulation call (128)")
    p.add_argument(
        "--param",
        action="append",
        type=_key_value,
        default=[],
        metavar="KEY=VALUE",
        help="model-parameter override for both models, repeatable "
        "(e.g. --param n_samples=4 for a smoke test)",
    )
    p.add_argument(
        "--env-kwarg",
        action="append",
        type=_key_value,
        default=[],
        metavar="KEY=VALUE",
        help="reading or parameter of the model(s) that accept it, repeatable "
        "(e.g. reading=paper: the metric model's paper reading; "
        "reading=collision-free: the topological one); files get a suffix naming it",
    )
    p.add_argument(
        "--borders",
        type=_borders,
        default=None,
        help="border methods of gamma measured on the same runs, comma-separated; "
        "the first is the headline (none,sphere,sphere_only)",
    )
    p.add_argument(
        "--fitness-border",
        default=None,
        help="border of the GA fitness (default: the first of --borders)",
    )
    p.add_argument(
        "--baselines",
        type=_names,
        default=None,
        help="optimisers run at the topological GA's budget, comma-separated, or 'none' (cmaes,sa)",
    )
    p.add_argument(
        "--ga-from",
        default=None,
        metavar="FILE",
        help="topological-ga: take the GA runs from this earlier topological_ga JSON and run "
        "only the baselines beside them (at their seeds and episodes)",
    )
    p.add_argument("--tag", default="", help="extra suffix of the file stems (e.g. seeds1-2)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
