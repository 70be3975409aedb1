"""The GA's operators (Appendix A), pure functions of arrays and a Generator.

Genes live on the grid of step `resolution` (0.001) inside [lower, upper]:
    q(x) = clip(round(x / resolution) * resolution, lower, upper).
Crossover swaps one locus; local mutation steps one gene by +-delta, delta
uniform on the grid of [0.001, 0.01]; global mutation redraws one gene;
selection is a roulette wheel on max(fitness, 0), with Goldberg's linear
scaling in the second half of the run.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from optimizers.common.base import GENE_LOWER, GENE_UPPER

__all__ = [
    "crossover",
    "global_mutation",
    "grid_uniform",
    "linear_scaling",
    "local_mutation",
    "quantize",
    "roulette_probabilities",
]


def quantize(
    x: npt.ArrayLike,
    lower: npt.ArrayLike = GENE_LOWER,
    upper: npt.ArrayLike = GENE_UPPER,
    resolution: float = 0.001,
) -> npt.NDArray[np.float64]:
    """Round genes to the grid of step `resolution` and clip them into [lower, upper].

    Args:
        x: (..., d) genes.
        lower: Scalar or (d,) lower bounds.
        upper: Scalar or (d,) upper bounds.
        resolution: Grid step (0.001 in the paper).

    Returns:
        (..., d) float64; k * resolution computed as k / (1 / resolution) when
        1 / resolution is an integer, so 0.123 is the double nearest 0.123.
    """
    xa = np.asarray(x, dtype=np.float64)
    inv = round(1.0 / resolution)
    if abs(inv * resolution - 1.0) < 1e-12:
        q = np.round(xa * inv) / inv
    else:
        q = np.round(xa / resolution) * resolution
    return np.clip(q, lower, upper)


def grid_uniform(
    rng: np.random.Generator,
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    resolution: float,
    size: int | tuple[int, ...],
) -> npt.NDArray[np.float64]:
    """Uniform draws on the grid points inside [lower, upper] (per dimension)."""
    k_lo = np.ceil(lower / resolution - 1e-9).astype(np.int64)
    k_hi = np.floor(upper / resolution + 1e-9).astype(np.int64)
    k = rng.integers(k_lo, k_hi + 1, size=size)
    return quantize(k * resolution, lower, upper, resolution)


def crossover(
    rng: np.random.Generator, a: npt.ArrayLike, b: npt.ArrayLike
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], int]:
    """Swap one gene between a and b (step c2).

    The locus k is uniform among the loci where a and b differ (uniform over
    all loci if they are equal), so that a crossover changes something when it
    can.

    Args:
        rng: Generator.
        a: (d,) first parent.
        b: (d,) second parent.

    Returns:
        (a', b', k): the children (copies) and the swapped locus.
    """
    a = np.array(a, dtype=np.float64)
    b = np.array(b, dtype=np.float64)
    differ = np.flatnonzero(a != b)
    loci = differ if differ.size else np.arange(a.size)
    k = int(rng.choice(loci))
    a[k], b[k] = b[k], a[k]
    return a, b, k


def local_mutation(
    rng: np.random.Generator,
    x: npt.ArrayLike,
    lower: npt.ArrayLike = GENE_LOWER,
    upper: npt.ArrayLike = GENE_UPPER,
    step: tuple[float, float] = (0.001, 0.01),
    resolution: float = 0.001,
) -> tuple[npt.NDArray[np.float64], int, float]:
    """Local mutation (m2): J_k <- q(J_k + s * delta), clipped to the gene range.

    delta is uniform on the grid points of [step[0], step[1]] (0.001 ... 0.010
    in the paper), s = +1 or -1 with probability 1/2 (SPEC adds the sign).

    Returns:
        (y, k, s * delta): the mutant (a copy), the locus, the signed step
        before clipping.
    """
    y = np.array(x, dtype=np.float64)
    lo = np.broadcast_to(np.asarray(lower, dtype=np.float64), y.shape)
    hi = np.broadcast_to(np.asarray(upper, dtype=np.float64), y.shape)
    k = int(rng.integers(y.size))
    n_lo = round(step[0] / resolution)
    n_hi = round(step[1] / resolution)
    delta = int(rng.integers(n_lo, n_hi + 1)) * resolution
    s = 1.0 if rng.random() < 0.5 else -1.0
    y[k] = quantize(y[k] + s * delta, lo[k], hi[k], resolution)
    return y, k, s * delta


def global_mutation(
    rng: np.random.Generator,
    x: npt.ArrayLike,
    lower: npt.ArrayLike = GENE_LOWER,
    upper: npt.ArrayLike = GENE_UPPER,
    resolution: float = 0.001,
) -> tuple[npt.NDArray[np.float64], int]:
    """Global mutation (m5): replace one gene J_k by a uniform grid draw in [lower, upper].

    Returns:
        (y, k): the mutant (a copy) and the locus.
    """
    y = np.array(x, dtype=np.float64)
    lo = np.broadcast_to(np.asarray(lower, dtype=np.float64), y.shape)
    hi = np.broadcast_to(np.asarray(upper, dtype=np.float64), y.shape)
    k = int(rng.integers(y.size))
    y[k] = grid_uniform(rng, lo[k : k + 1], hi[k : k + 1], resolution, 1)[0]
    return y, k


def linear_scaling(fitness: npt.ArrayLike, multiple: float = 2.0) -> npt.NDArray[np.float64]:
    """Goldberg's linear fitness scaling f' = a f + b (Goldberg 1989, ch. 3).

    Normal case: the mean is kept and the maximum becomes `multiple` x mean.
    If that would make the minimum negative, Goldberg scales as far as
    possible instead: the mean is kept and the minimum becomes 0 (the maximum
    is then below multiple x mean). This is how this project reads SPEC's
    "clipped at 0": the map stays linear, so the mean is preserved and no
    scaled fitness is negative. Negative raw values are first set to 0; equal
    values are returned unchanged.

    Args:
        fitness: (n,) raw fitness.
        multiple: C_mult, the expected copies of the best (2 in the paper).

    Returns:
        (n,) scaled fitness >= 0.
    """
    f = np.maximum(np.asarray(fitness, dtype=np.float64), 0.0)
    if f.size == 0:
        return f.copy()
    avg, fmax, fmin = float(f.mean()), float(f.max()), float(f.min())
    if fmax - avg <= 1e-12 * max(1.0, abs(avg)):
        return f.copy()
    if fmin > (multiple * avg - fmax) / (multiple - 1.0):
        # f'(avg) = avg, f'(fmax) = multiple * avg.
        delta = fmax - avg
        a = (multiple - 1.0) * avg / delta
        b = avg * (fmax - multiple * avg) / delta
    else:
        # f'(avg) = avg, f'(fmin) = 0.
        delta = avg - fmin
        a = avg / delta
        b = -fmin * avg / delta
    return np.maximum(a * f + b, 0.0)  # max() only removes rounding below 0


def roulette_probabilities(
    fitness: npt.ArrayLike, eligible: npt.ArrayLike | None = None
) -> npt.NDArray[np.float64]:
    """Roulette-wheel selection probabilities P(i) = f_i / sum_j f_j over the eligible members.

    Args:
        fitness: (n,) fitness (negative values count as 0).
        eligible: (n,) bool, members on the wheel; None = all.

    Returns:
        (n,) probabilities summing to 1 (0 for ineligible members); uniform
        over the eligible ones if their fitness sums to 0.

    Raises:
        ValueError: If no member is eligible.
    """
    f = np.maximum(np.asarray(fitness, dtype=np.float64), 0.0)
    m = np.ones(f.shape, dtype=bool) if eligible is None else np.asarray(eligible, dtype=bool)
    if not m.any():
        raise ValueError("roulette wheel with no eligible member")
    w = np.where(m, f, 0.0)
    total = w.sum()
    if total <= 0.0:
        w = m.astype(np.float64)
        total = w.sum()
    return w / total
