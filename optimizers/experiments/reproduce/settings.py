"""The options of one `reproduce` invocation and the models' parameters they give."""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from flock_env.params import FlockParams, MetricParams, TopologicalParams

__all__ = [
    "DEFAULT_BORDERS",
    "PAPER_OPTIMAL_METRIC_J",
    "STARLING",
    "STEM_SEP",
    "Settings",
    "model_params",
    "params_dict",
]

#: Border methods measured by default on every simulated run (SPEC section 6 and
#: docs/MODEL.md): the plain gamma, SPEC's sphere extraction, and the reading
#: that removes the agents outside the sphere.
DEFAULT_BORDERS: tuple[str, ...] = ("none", "sphere", "sphere_only")

#: Separates a target's file stem from the suffix of its env kwargs and tag.
STEM_SEP = "__"

#: The paper's optimal metric weights (GA Case 3, the one the paper analyses
#: further: Fig. N_Gamma_Result, R^3(n), Gamma(r)), scaled to max J_k = 1.
PAPER_OPTIMAL_METRIC_J: tuple[float, float, float] = (0.190, 0.895, 1.0)

#: Empirical starling behaviour (Ballerini et al. 2008, SPEC section 7).
STARLING = {
    "gamma1_min": 0.8,  # gamma(1) above 0.8
    "anisotropic_up_to": 6,  # gamma > 1/3 up to n = 6, about 1/3 beyond
    "n_c": 6.5,  # topological range
    "n_c_sd": 0.9,
    "aspect": (1.0, 2.8, 5.6),
}


@dataclass(frozen=True)
class Settings:
    """The options of one `reproduce` invocation (shared by every target).

    Attributes:
        out: Output directory; each target writes `<FILE>.json` and PNGs into it.
        trials: M, trials per weight vector of the headline numbers (the paper: 1000).
        seed: Root seed of every trial stream and of the GA runs.
        params: Overrides applied to BOTH models' parameters (e.g. n_samples=4,
            n_agents=30 for a smoke test). Empty = the paper's Tables 1 and 5.
        generations: GA generations G; None = the paper's 25.
        ga_runs: Independent GA runs of the metric model (the paper: 3).
        ga_trials: Trials per GA fitness evaluation (the paper: 8).
        side_trials: Trials of the secondary numbers (GA held-out check,
            structure, secondary topological readings); None = min(trials, 200).
        survey_weights: Random weight vectors per reading in the topological
            feasibility survey.
        n_max: Largest neighbour rank n of gamma(n) and R^3(n) (the paper: 25);
            capped at N - 1.
        batch: Flocks simulated per call of the batched simulation.
        progress: Show tqdm progress bars on stderr.
        command: The command line, recorded in every JSON file.
        env_kwargs: Overrides applied to each model whose parameters accept
            them (`--env-kwarg`, e.g. reading=paper reaches the metric model
            only, reading=collision-free the topological one); a key no model
            accepts is an error. A target run with env kwargs writes its files
            under a stem with a suffix naming them (`stem`), so that the runs
            of several readings sit side by side in one directory.
        borders: Border methods of gamma measured on the same simulated runs;
            the first is the headline (and the GA's fitness border unless
            `fitness_border` says otherwise).
        fitness_border: Border of the GA fitness; None = borders[0].
        tag: Extra file-stem suffix (e.g. to keep GA runs of other seeds apart).
        baselines: Optimisers run at the GA's budget beside the topological GA.
        ga_from: A topological_ga JSON of an earlier run: topological-ga runs
            only the baselines, beside that file's GA runs (their seeds and
            episodes); None = run the GA.
    """

    out: Path
    trials: int = 1000
    seed: int = 0
    params: dict[str, Any] = field(default_factory=dict)
    generations: int | None = None
    ga_runs: int = 3
    ga_trials: int = 8
    side_trials: int | None = None
    survey_weights: int = 48
    n_max: int = 25
    batch: int = 128
    progress: bool = True
    command: str = ""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    borders: tuple[str, ...] = DEFAULT_BORDERS
    fitness_border: str | None = None
    tag: str = ""
    baselines: tuple[str, ...] = ("cmaes", "sa")
    ga_from: Path | None = None

    def __post_init__(self) -> None:
        """Check the values and name the wrong one."""
        for name, low in (
            ("trials", 2),
            ("ga_runs", 1),
            ("ga_trials", 1),
            ("survey_weights", 1),
            ("n_max", 1),
            ("batch", 1),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
        for name in ("seed",):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
        for name in ("generations", "side_trials"):
            value = getattr(self, name)
            if value is not None and (
                isinstance(value, bool) or not isinstance(value, int) or value < 1
            ):
                raise ValueError(f"{name} must be None or an integer >= 1, got {value!r}")
        object.__setattr__(self, "out", Path(self.out))
        if self.ga_from is not None:
            object.__setattr__(self, "ga_from", Path(self.ga_from))
            if not self.ga_from.is_file():
                raise ValueError(f"ga_from must be an existing JSON file, got {self.ga_from}")
        object.__setattr__(self, "borders", tuple(self.borders))
        from flock_env.measures import BORDERS

        if not self.borders:
            raise ValueError("borders must name at least one border method")
        for b in (*self.borders, *([self.fitness_border] if self.fitness_border else [])):
            if b not in BORDERS:
                raise ValueError(f"border must be one of {BORDERS}, got {b!r}")
        if len(set(self.borders)) != len(self.borders):
            raise ValueError(f"borders must not repeat, got {self.borders!r}")
        if self.tag and not re.fullmatch(r"[A-Za-z0-9.=+-]+", self.tag):
            raise ValueError(f"tag must be letters, digits and . = + -, got {self.tag!r}")
        # Which model takes which env kwarg: each key goes to every model that
        # accepts it (name and value); a key no model accepts is an error.
        routed: dict[str, dict[str, Any]] = {"metric": {}, "topological": {}}
        for key, value in self.env_kwargs.items():
            errors = []
            for model in routed:
                try:
                    model_params(model, self, **{key: value})
                except ValueError as exc:
                    errors.append(f"{model}: {exc}")
                else:
                    routed[model][key] = value
            if not any(key in r for r in routed.values()):
                raise ValueError(f"--env-kwarg {key}={value!r} fits no model ({'; '.join(errors)})")
        object.__setattr__(self, "_routed", routed)
        # Fail now, not an hour later, on a bad parameter override.
        model_params("metric", self, **routed["metric"])
        model_params("topological", self, **routed["topological"])

    def model_kwargs(self, model: str) -> dict[str, Any]:
        """The env kwargs that reach `model` ("metric" or "topological")."""
        return dict(self._routed[model])  # type: ignore[attr-defined]

    def stem(self, file: str) -> str:
        """A target's file stem with the suffix of the env kwargs and the tag.

        E.g. "table3" with reading=paper -> "table3__reading-paper"; no env kwargs
        and no tag -> "table3" (the SPEC reading's files keep their names).
        """
        parts = [f"{k}-{v}" for k, v in sorted(self.env_kwargs.items())]
        if self.tag:
            parts.append(self.tag)
        clean = [re.sub(r"[^A-Za-z0-9._=+-]", "", p) for p in parts]
        return f"{file}{STEM_SEP}{'_'.join(clean)}" if clean else file

    @property
    def reading_label(self) -> str:
        """Human label of the env kwargs, e.g. "reading=paper" ("defaults" if none)."""
        return ", ".join(f"{k}={v}" for k, v in sorted(self.env_kwargs.items())) or "defaults"

    @property
    def side(self) -> int:
        """Trials of the secondary numbers."""
        return self.side_trials if self.side_trials is not None else min(self.trials, 200)

    def n_max_for(self, params: FlockParams) -> int:
        """n_max capped at N - 1 (a smoke test may use fewer agents)."""
        return min(self.n_max, params.n_agents - 1)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the settings."""
        d = asdict(self)
        d["out"] = str(self.out)
        d["ga_from"] = None if self.ga_from is None else str(self.ga_from)
        d["side_trials"] = self.side
        d["routed_env_kwargs"] = self._routed  # type: ignore[attr-defined]
        return d


def model_params(model: str, settings: Settings, **extra: Any) -> FlockParams:
    """The model's parameters: the paper's defaults, settings.params, the env kwargs, extra.

    The env kwargs are those of `settings.env_kwargs` that this model accepts.

    Args:
        model: "metric" or "topological".
        settings: The run's settings (its `params` overrides apply to both models).
        **extra: Further overrides of this experiment (e.g. a topological reading).

    Returns:
        MetricParams or TopologicalParams.

    Raises:
        ValueError: Unknown model, or a bad override (the message names it).
    """
    cls = {"metric": MetricParams, "topological": TopologicalParams}.get(model)
    if cls is None:
        raise ValueError(f"model must be 'metric' or 'topological', got {model!r}")
    routed = getattr(settings, "_routed", {}).get(model, {})
    try:
        return cls().replace(**{**settings.params, **routed, **extra})
    except TypeError as exc:
        raise ValueError(str(exc)) from exc


def params_dict(params: FlockParams) -> dict[str, Any]:
    """The resolved parameters as a JSON-ready dict (what a run really used)."""
    return asdict(params)
