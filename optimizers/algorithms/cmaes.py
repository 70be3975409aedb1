"""CMA-ES through pycma's ask/tell (`cma.CMAEvolutionStrategy`), maximising fitness.

pycma minimises: each candidate is told a loss by Deb's feasibility rules
(`optimizers.algorithms.feasibility.penalized_losses`): every infeasible
candidate ranks below every feasible one, and among infeasible ones only the
number of violated trials counts.

pycma's update (for the record; pycma does it, see `cma.purecma`):
    x_i = m + sigma * B D z_i,  z_i ~ N(0, I)            sample (ask)
    m <- sum_i w_i x_{i:lambda}                           recombine the mu best
    p_sigma, p_c evolution paths; C <- rank-one + rank-mu update
    sigma <- sigma * exp((c_sigma / d_sigma) (|p_sigma| / E|N(0, I)| - 1))
Bounds [lower, upper] are handled by pycma's BoundTransform, so every asked
candidate is inside the box. The initial step size is `sigma0` times the box
width in each coordinate (option CMA_stds).

Seeding: pycma's default normal sampler is numpy's global `np.random.randn`;
here it is a picklable sampler around the optimiser's own Generator (option
`randn`), so no global RNG is touched and the state pickles whole. Files and
printing are off (verbose=-9, verb_log=0, verb_disp=0).

Restarts: pycma stops by itself (flat fitness, e.g. a batch where every
candidate collided in every trial, or tolfun / tolx after convergence). A run
with a budget must spend it, so without `max_iterations` a stopped CMA-ES is
restarted from a new uniform x0 with sigma0 (the sampler's stream goes on;
`restarts` counts them) and never stops by itself; with `max_iterations`
pycma's stop ends the run.

Recommendation: the incumbent, the best feasible candidate evaluated
(`Optimizer.recommend`), like every optimiser of the suite. The distribution
mean (pycma's `result.xfavorite`, `opt.es.result.xfavorite`) is not used: it
may never have been evaluated and may collide, and the run's headline is the
recommendation re-evaluated on held-out trials, which removes the upward bias
of its search fitness.
"""

from __future__ import annotations

import base64
import math
import pickle
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.algorithms.feasibility import penalized_losses
from optimizers.common.base import Optimizer
from optimizers.common.eval_result import EvalResult
from optimizers.common.params import Params, plain
from optimizers.common.validation import check_float, check_positive_int

__all__ = ["CMAES", "CMAESParams", "CMAESState", "penalized_losses"]

#: pycma options this wrapper sets itself (bounds, seeding, silence) or names as arguments.
RESERVED_OPTIONS = ("bounds", "CMA_stds", "randn", "seed", "verbose", "verb_log", "verb_disp",
                    "verb_filenameprefix", "popsize", "maxiter")  # fmt: skip


class _Randn:
    """A picklable standard-normal sampler with pycma's `randn(*shape)` signature."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def __call__(self, *shape: int) -> npt.NDArray[np.float64]:
        return self.rng.standard_normal(shape)


@dataclass(frozen=True)
class CMAESParams(Params):
    """CMA-ES's hyperparameters, validated once.

    Attributes:
        sigma0: Initial step size as a fraction of the box width (0.25).
        popsize: lambda; None = pycma's default 4 + floor(3 ln d).
        x0: Initial mean (d,); None = a uniform draw in the box.
        max_iterations: pycma's maxiter; None = restart whenever pycma stops,
            until the budget is spent. When given, the optimiser counts as
            terminating (budget=None allowed) and pycma's stop is final.
        options: Further pycma options (dict); those in RESERVED_OPTIONS raise.
    """

    sigma0: float = 0.25
    popsize: int | None = None
    x0: tuple[float, ...] | None = None
    max_iterations: int | None = None
    options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._set("sigma0", check_float("sigma0", self.sigma0, 0.0, low_open=True))
        if self.popsize is not None:
            self._set("popsize", check_positive_int("popsize", self.popsize, 2))
        if self.max_iterations is not None:
            self._set("max_iterations", check_positive_int("max_iterations", self.max_iterations))
        if self.x0 is not None:
            x0 = np.asarray(self.x0, dtype=np.float64)
            if x0.ndim != 1:
                raise ValueError(f"x0 must be a sequence of d numbers, got {self.x0!r}")
            self._set("x0", tuple(x0.tolist()))
        self._set("options", dict(self.options or {}))
        clash = sorted(set(self.options) & set(RESERVED_OPTIONS))
        if clash:
            raise ValueError(f"options may not set {clash}; use the named arguments")


@dataclass
class CMAESState:
    """What CMA-ES's tell changes.

    Attributes:
        es: pycma's CMAEvolutionStrategy (mean m, sigma, C, the evolution paths).
        asked: pycma's own solutions of the pending ask (told back as they were).
        restarts: Restarts after pycma stopped (module docstring).
        iterations_before: pycma iterations of the earlier restarts.
    """

    es: Any
    asked: list[npt.NDArray[np.float64]] = field(default_factory=list)
    restarts: int = 0
    iterations_before: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable: pycma's object pickled into an ASCII string."""
        return {
            "es": base64.b64encode(pickle.dumps(self.es)).decode("ascii"),
            "asked": [x.tolist() for x in self.asked],
            "restarts": self.restarts,
            "iterations_before": self.iterations_before,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CMAESState:
        """Inverse of `to_dict` (it unpickles: load only states you wrote)."""
        return cls(
            es=pickle.loads(base64.b64decode(d["es"])),
            asked=[np.asarray(x, dtype=np.float64) for x in d["asked"]],
            restarts=int(d.get("restarts", 0)),  # absent in older states
            iterations_before=int(d.get("iterations_before", 0)),
        )


class CMAES(Optimizer):
    """CMA-ES (pycma) with bounds, seeding, silence and a feasibility penalty.

    Args:
        dim: Number of genes.
        lower, upper: Box, default [0.001, 0.999].
        seed: Seed of the optimiser's Generator (x0 and pycma's sampler).
        **hyperparameters: The fields of `CMAESParams` (an unknown name raises TypeError).
    """

    name = "cmaes"

    Params = CMAESParams

    def _init(self) -> CMAESState:
        # x0 first, then the sampler's seed: both from the optimiser's Generator.
        p = self.params
        x0 = self._uniform(1)[0] if p.x0 is None else np.asarray(p.x0)
        if x0.shape != (self.dim,) or np.any(x0 < self.lower) or np.any(x0 > self.upper):
            raise ValueError(f"x0 must have shape ({self.dim},) and lie in the bounds")
        randn = _Randn(np.random.default_rng(self.rng.integers(2**63)))
        return CMAESState(es=self._strategy(x0, randn))

    @property
    def es(self) -> Any:
        """The CMAEvolutionStrategy (pycma) of the current restart."""
        return self.state.es

    @property
    def restarts(self) -> int:
        """Restarts after pycma stopped."""
        return self.state.restarts

    @property
    def terminates(self) -> bool:
        """True when max_iterations is set (pycma's own maxiter is huge)."""
        return self.params.max_iterations is not None

    def _strategy(self, x0: npt.NDArray[np.float64], randn: _Randn) -> Any:
        """A pycma CMAEvolutionStrategy at mean x0 with step sigma0 x box width."""
        import cma  # a hard dependency; imported here to keep `import optimizers` light

        opts = {
            **self.params.options,
            "bounds": [self.lower.tolist(), self.upper.tolist()],
            "CMA_stds": (self.upper - self.lower).tolist(),
            "randn": randn,
            "seed": math.nan,  # "do not seed np.random": our randn does the sampling
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
            "verb_filenameprefix": "",
        }
        if self.params.popsize is not None:
            opts["popsize"] = self.params.popsize
        if self.params.max_iterations is not None:
            opts["maxiter"] = self.params.max_iterations
        return cma.CMAEvolutionStrategy(x0.tolist(), self.params.sigma0, opts)

    def _ask(self) -> npt.NDArray[np.float64]:
        s = self.state
        if self.params.max_iterations is None and s.es.countiter > 0 and s.es.stop():
            # pycma's stop (flat batch, tolfun, tolx) would end the run before its
            # budget: restart from a new uniform x0; the sampler's stream goes on.
            s.iterations_before += int(s.es.countiter)
            s.es = self._strategy(self._uniform(1)[0], s.es.opts["randn"])
            s.restarts += 1
        # x_i = m + sigma B D z_i, mapped into the box by pycma's BoundTransform.
        s.asked = [np.asarray(x, dtype=np.float64) for x in s.es.ask()]
        self.generation = s.iterations_before + int(s.es.countiter)
        return np.array(s.asked)

    def _tell(self, candidates: npt.NDArray[np.float64], results: list[EvalResult]) -> None:
        s = self.state
        # Tell pycma the very arrays it asked (the public ask may have clipped
        # rounding-level excursions), with Deb's penalised losses (pycma minimises).
        s.es.tell(s.asked, penalized_losses(results).tolist())
        s.asked = []
        self.generation = s.iterations_before + int(s.es.countiter)

    def _stop(self) -> dict[str, Any]:
        # Without max_iterations pycma's stop triggers a restart (`_ask`), not an end.
        if self.es.countiter == 0 or self.params.max_iterations is None:
            return {}
        return {str(k): plain(v) for k, v in dict(self.es.stop()).items()}
