"""The search box: the default gene range of J and the checks every optimiser's box passes."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from optimizers.common.validation import is_int

__all__ = ["GENE_LOWER", "GENE_UPPER", "Bounds", "as_bounds", "check_box"]

Bounds = float | Sequence[float] | npt.NDArray[np.float64]

#: Default gene range of the flock weights J_k (SPEC section 8).
GENE_LOWER = 0.001
GENE_UPPER = 0.999


def as_bounds(value: Bounds, dim: int, what: str) -> npt.NDArray[np.float64]:
    """A scalar or (dim,) bound as a finite (dim,) float64 array.

    Raises:
        ValueError: Wrong shape or a non-finite value (the message names `what`).
    """
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(dim, float(arr))
    if arr.shape != (dim,):
        raise ValueError(f"{what} must be a scalar or have shape ({dim},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite, got {arr.tolist()}")
    return arr


def check_box(
    dim: int, lower: Bounds, upper: Bounds, seed: int
) -> tuple[int, npt.NDArray[np.float64], npt.NDArray[np.float64], int]:
    """The search box and seed every optimiser and policy search is built with.

    Returns:
        (dim, lower (dim,), upper (dim,), seed) as int, float64 arrays, int.

    Raises:
        ValueError: dim < 1, seed < 0, malformed bounds, or lower >= upper somewhere.
    """
    if not is_int(dim) or dim < 1:
        raise ValueError(f"dim must be an integer >= 1, got {dim!r}")
    if not is_int(seed) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    lo = as_bounds(lower, int(dim), "lower")
    hi = as_bounds(upper, int(dim), "upper")
    if not np.all(lo < hi):
        raise ValueError(f"lower must be < upper in every dimension, got {lo} and {hi}")
    return int(dim), lo, hi, int(seed)
