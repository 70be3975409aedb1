"""The search box: scalar or per-gene bounds, and the errors that name what is wrong."""

from __future__ import annotations

import numpy as np
import pytest

from optimizers.common.bounds import GENE_LOWER, GENE_UPPER, as_bounds, check_box


def test_scalar_and_vector_bounds() -> None:
    dim, lo, hi, seed = check_box(3, GENE_LOWER, [0.5, 0.6, GENE_UPPER], np.int64(4))
    assert (dim, seed) == (3, 4) and isinstance(seed, int)
    np.testing.assert_array_equal(lo, [0.001] * 3)
    np.testing.assert_array_equal(hi, [0.5, 0.6, 0.999])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((0, 0.0, 1.0, 0), "dim"),
        ((True, 0.0, 1.0, 0), "dim"),
        ((2, 0.0, 1.0, -1), "seed"),
        ((2, 0.5, 0.5, 0), "lower must be < upper"),
        ((2, [0.0, 0.1, 0.2], 1.0, 0), r"lower must be a scalar or have shape \(2,\)"),
        ((2, 0.0, [1.0, np.inf], 0), "upper must be finite"),
    ],
)
def test_bad_boxes_raise_naming_the_argument(args: tuple, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_box(*args)


def test_as_bounds_broadcasts_a_scalar() -> None:
    np.testing.assert_array_equal(as_bounds(0.25, 4, "lower"), [0.25] * 4)
