"""The ask/tell base class of every optimiser (bookkeeping written once).

The suite MAXIMISES the fitness (mean gamma(1) over trials). An optimiser is a
state machine driven by

    X = opt.ask()                      # (n, d) candidates inside the bounds
    opt.tell(X, objective.evaluate(X, seeds))

The public `ask`/`tell` do the bookkeeping (shape and bounds checks, counting
evaluations and episodes, best-so-far feasible); subclasses write `_ask`/`_tell`
(and optionally `_stop`, `_recommend`). An algorithm in the evosax shape keeps
its hyperparameters in a frozen `optimizers.common.params.Params` dataclass and
everything `tell` changes in `self.state`, a dataclass with `to_dict` /
`from_dict`: save and resume then come free (`_state_dict`, `_load_state_dict`).

Contract:
- `ask()` clips the subclass's candidates into [lower, upper] (guarding only
  against rounding; subclasses already sample inside) and returns a copy.
  Calling `ask()` twice without `tell()`, or after `stop()` is non-empty,
  raises RuntimeError.
- `tell(candidates, results)` must receive exactly the candidates of the last
  ask: wrong shape, non-finite values, values outside the bounds, or any other
  difference -> ValueError; len(results) != n -> ValueError; a result that is
  not an EvalResult -> ValueError. `tell` without a pending ask -> RuntimeError.
- Hyperparameters are keyword-only constructor arguments of each subclass, so
  an unknown one raises TypeError; a bad value raises ValueError.
- `state_dict()` is JSON-serialisable (lists, ints, floats, strings, None);
  `load_state_dict(state)` on an optimiser built with the same name, dim,
  bounds, seed and hyperparameters restores it exactly: subsequent asks are
  identical. `Optimizer.from_state_dict(state)` builds and loads in one go.
- `tell_truncated(candidates, results)` reports only the first rows of the
  pending ask, when the budget cannot pay for the whole batch (the driver's
  last batch). The counters and the incumbent see them; the algorithm's
  update does not (a partial generation would bias it), and the optimiser
  stops: `stop()` returns {"truncated": rows told}.
- `recommend()` is the incumbent: the best feasible candidate told, by the
  fitness of its evaluation (every ask of a run draws fresh trial seeds); the
  least violating candidate when nothing feasible was told. A subclass may
  override it only with a candidate it has evaluated.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from optimizers.common.bounds import GENE_LOWER, GENE_UPPER, Bounds, as_bounds, check_box
from optimizers.common.eval_result import EvalResult
from optimizers.common.incumbent import Incumbent
from optimizers.common.search import BoxSearch

# The box helpers live in optimizers.common.bounds; they stay importable from here.
__all__ = ["GENE_LOWER", "GENE_UPPER", "Bounds", "Optimizer", "as_bounds", "check_box"]


class Optimizer(BoxSearch, ABC):
    """Batch ask/tell optimiser that MAXIMISES fitness over a box.

    Args:
        dim: Number of genes d >= 1.
        lower: Lower bounds, scalar or (d,); default 0.001 (SPEC section 8).
        upper: Upper bounds, scalar or (d,); default 0.999; lower < upper.
        seed: Non-negative integer seed of the optimiser's own Generator
            (trial seeds are the driver's business, not the optimiser's).
        **hyperparameters: The fields of the class's `Params` (`BoxSearch`).

    Attributes:
        name: Registry name (class attribute).
        dim, lower, upper, seed: As given; lower/upper as (d,) arrays.
        rng: The optimiser's numpy Generator (no global RNG anywhere).
        generation: The optimiser's generation/iteration counter, for records.
        phase: The optimiser's current phase label, for records.
        n_asks, n_tells: Number of ask / tell calls completed.
        evaluations: Number of candidate results told.
        episodes: Sum of `EvalResult.episodes` told.
        incumbent: The best candidates told (`best_x`, `best_result` read it).
        state: The algorithm's state dataclass (with `to_dict` / `from_dict`;
            its `to_dict()` is the "algorithm" entry of the state dict), or
            None for an optimiser that writes `_state_dict` itself.
    """

    name: ClassVar[str] = "base"
    state: Any = None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        # (dim, lower, upper, seed, **hyperparameters): checked by BoxSearch.
        super().__init__(*args, **kwargs)
        self.rng = np.random.default_rng(self.seed)
        self.generation = 0
        self.phase = ""
        self.n_asks = 0
        self.n_tells = 0
        self.evaluations = 0
        self.episodes = 0
        self.incumbent = Incumbent()
        self._pending: npt.NDArray[np.float64] | None = None
        self._truncated: int | None = None  # rows of a truncated last batch
        # The algorithm's initial state, drawn after the Generator is made (evosax's `init`).
        self.state = self._init()

    # ------------------------------------------------------------------ public
    @property
    def best_x(self) -> npt.NDArray[np.float64] | None:
        """(d,) the best feasible candidate told so far, or None."""
        return self.incumbent.x

    @property
    def best_result(self) -> EvalResult | None:
        """The EvalResult of `best_x`, or None."""
        return self.incumbent.result

    @property
    def best_fitness(self) -> float | None:
        """Fitness of `best_x`, or None if nothing feasible was told yet."""
        return None if self.best_result is None else self.best_result.fitness

    @property
    def pending(self) -> bool:
        """True between an `ask()` and its `tell()`."""
        return self._pending is not None

    @property
    def terminates(self) -> bool:
        """True if `stop()` eventually becomes non-empty without a budget."""
        return False

    def ask(self) -> npt.NDArray[np.float64]:
        """Return the next batch of candidates.

        Returns:
            (n, d) float64 array inside [lower, upper], n >= 1.

        Raises:
            RuntimeError: If the previous ask was not told, or the optimiser
                has stopped.
        """
        if self._pending is not None:
            raise RuntimeError(f"{self.name}: tell() must be called before the next ask()")
        reason = self.stop()
        if reason:
            raise RuntimeError(f"{self.name}: ask() after the optimiser stopped: {reason}")
        X = np.array(self._ask(), dtype=np.float64)
        if X.ndim != 2 or X.shape[0] < 1 or X.shape[1] != self.dim:
            raise RuntimeError(
                f"{self.name}._ask returned shape {X.shape}, expected (n >= 1, {self.dim})"
            )
        if not np.all(np.isfinite(X)):
            raise RuntimeError(f"{self.name}._ask returned non-finite candidates")
        X = np.clip(X, self.lower, self.upper)
        self._pending = X.copy()
        self.n_asks += 1
        return X.copy()

    def tell(self, candidates: npt.ArrayLike, results: Sequence[EvalResult]) -> None:
        """Report the results of the last ask.

        Args:
            candidates: (n, d) exactly the candidates returned by the last ask.
            results: n EvalResults, in the order of the candidates.

        Raises:
            RuntimeError: If there is no pending ask.
            ValueError: On any mismatch described in the module docstring.
        """
        if self._pending is None:
            raise RuntimeError(f"{self.name}: tell() without a pending ask()")
        C = np.asarray(candidates, dtype=np.float64)
        if C.shape != self._pending.shape:
            raise ValueError(
                f"candidates have shape {C.shape}, the last ask returned {self._pending.shape}"
            )
        if not np.all(np.isfinite(C)):
            raise ValueError("candidates contain non-finite values")
        outside = np.any((C < self.lower) | (C > self.upper), axis=1)
        if outside.any():
            raise ValueError(
                f"candidates outside the bounds [lower, upper] at rows "
                f"{np.flatnonzero(outside).tolist()}"
            )
        if not np.array_equal(C, self._pending):
            raise ValueError("candidates differ from those returned by the last ask()")
        results = self._check_results(C, results)
        # Bookkeeping first, so that _tell sees counters that include this batch.
        self._pending = None
        self.n_tells += 1
        self._count(C, results)
        self._tell(C.copy(), results)

    def tell_truncated(self, candidates: npt.ArrayLike, results: Sequence[EvalResult]) -> None:
        """Report the first rows of the last ask, the only ones the budget paid for.

        The evaluations count (episodes, evaluations, incumbent) but the
        algorithm is not updated, and the optimiser stops afterwards
        (`stop()` == {"truncated": rows}). The driver calls it for the last
        batch of a run whose budget cannot pay for the whole ask.

        Args:
            candidates: (k, d), the first k rows of the last ask, 1 <= k <= n.
            results: k EvalResults.

        Raises:
            RuntimeError: If there is no pending ask.
            ValueError: If the rows are not a leading part of the last ask.
        """
        if self._pending is None:
            raise RuntimeError(f"{self.name}: tell_truncated() without a pending ask()")
        C = np.asarray(candidates, dtype=np.float64)
        k = C.shape[0] if C.ndim == 2 else -1
        if not 1 <= k <= self._pending.shape[0] or not np.array_equal(C, self._pending[:k]):
            raise ValueError("tell_truncated needs the first k >= 1 rows of the last ask()")
        results = self._check_results(C, results)
        self._pending = None
        self.n_tells += 1
        self._count(C, results)
        self._truncated = k

    def _check_results(
        self, C: npt.NDArray[np.float64], results: Sequence[EvalResult]
    ) -> list[EvalResult]:
        results = list(results)
        if len(results) != C.shape[0]:
            raise ValueError(f"got {len(results)} results for {C.shape[0]} candidates")
        for i, r in enumerate(results):
            if not isinstance(r, EvalResult):
                raise ValueError(f"results[{i}] is {type(r).__name__}, not an EvalResult")
        return results

    def _count(self, C: npt.NDArray[np.float64], results: list[EvalResult]) -> None:
        """Counters and incumbents of told rows (C (n, d), n results)."""
        self.evaluations += len(results)
        for x, r in zip(C, results, strict=True):
            self.episodes += r.episodes
            self.incumbent.update(x, r)

    def stop(self) -> dict[str, Any]:
        """Termination criteria met so far; empty means go on."""
        if self._truncated is not None:
            return {"truncated": self._truncated}
        return dict(self._stop())

    def recommend(self) -> npt.NDArray[np.float64]:
        """The optimiser's current estimate of the maximiser.

        Returns:
            (d,) float64 inside the bounds: the best feasible candidate told
            so far (the incumbent), else the candidate with the fewest
            violated trials (then highest fitness). Every optimiser of the
            suite keeps this rule, so a recommendation is always a candidate
            the run evaluated.

        Raises:
            RuntimeError: If nothing has been told yet and the subclass has no
                estimate of its own.
        """
        x = np.array(self._recommend(), dtype=np.float64).reshape(self.dim)
        return np.clip(x, self.lower, self.upper)

    def state_dict(self) -> dict[str, Any]:
        """The whole state as a JSON-serialisable dict (see module docstring)."""
        return {
            "name": self.name,
            "dim": self.dim,
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "seed": self.seed,
            "hyperparameters": self.hyperparameters,
            "rng": copy.deepcopy(self.rng.bit_generator.state),
            "generation": self.generation,
            "phase": self.phase,
            "n_asks": self.n_asks,
            "n_tells": self.n_tells,
            "evaluations": self.evaluations,
            "episodes": self.episodes,
            "pending": None if self._pending is None else self._pending.tolist(),
            "truncated": self._truncated,
            **self.incumbent.to_dict(),
            "algorithm": copy.deepcopy(self._state_dict()),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a state produced by `state_dict()` of an identical optimiser.

        Raises:
            ValueError: If name, dim, bounds, seed or hyperparameters differ.
        """
        for key, mine in (
            ("name", self.name),
            ("dim", self.dim),
            ("lower", self.lower.tolist()),
            ("upper", self.upper.tolist()),
            ("seed", self.seed),
            ("hyperparameters", self.hyperparameters),
        ):
            if state.get(key) != mine:
                raise ValueError(
                    f"state_dict {key}={state.get(key)!r} does not match this optimiser's {mine!r}"
                )
        self.rng.bit_generator.state = copy.deepcopy(state["rng"])
        self.generation = int(state["generation"])
        self.phase = str(state["phase"])
        self.n_asks = int(state["n_asks"])
        self.n_tells = int(state["n_tells"])
        self.evaluations = int(state["evaluations"])
        self.episodes = int(state["episodes"])
        p = state["pending"]
        self._pending = None if p is None else np.asarray(p, dtype=np.float64)
        t = state.get("truncated")  # absent in states written before truncation existed
        self._truncated = None if t is None else int(t)
        self.incumbent = Incumbent.from_dict(state)
        self._load_state_dict(copy.deepcopy(state["algorithm"]))

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> Optimizer:
        """Build an optimiser of this class from its state dict and load it."""
        opt = cls(
            state["dim"],
            np.asarray(state["lower"]),
            np.asarray(state["upper"]),
            state["seed"],
            **state["hyperparameters"],
        )
        opt.load_state_dict(state)
        return opt

    # -------------------------------------------------------------- subclasses
    def _init(self) -> Any:
        """The algorithm's initial state (a dataclass with to_dict/from_dict), or None."""
        return None

    @abstractmethod
    def _ask(self) -> npt.NDArray[np.float64]:
        """Return (n, d) candidates (the public ask clips and records them)."""

    @abstractmethod
    def _tell(self, candidates: npt.NDArray[np.float64], results: list[EvalResult]) -> None:
        """Update the algorithm with validated candidates (n, d) and n results."""

    def _stop(self) -> dict[str, Any]:
        return {}

    def _recommend(self) -> npt.NDArray[np.float64]:
        x = self.incumbent.best()
        if x is not None:
            return x
        raise RuntimeError(f"{self.name}: recommend() before any result was told")

    def _state_dict(self) -> dict[str, Any]:
        return {} if self.state is None else self.state.to_dict()

    def _load_state_dict(self, state: dict[str, Any]) -> None:
        if self.state is not None:
            self.state = type(self.state).from_dict(state)

    # ----------------------------------------------------------------- helpers
    def _uniform(self, n: int) -> npt.NDArray[np.float64]:
        """(n, d) independent uniform draws in the box from `self.rng`."""
        return self.lower + (self.upper - self.lower) * self.rng.random((n, self.dim))

    def __repr__(self) -> str:
        hp = ", ".join(f"{k}={v!r}" for k, v in self._hyperparameters.items())
        return f"{type(self).__name__}(dim={self.dim}, seed={self.seed}{', ' if hp else ''}{hp})"
