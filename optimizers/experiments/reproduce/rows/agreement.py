"""When a number of ours agrees with the paper's: both sampling errors, 95%."""

from __future__ import annotations

__all__ = ["PAPER_TRIALS", "gamma_agrees", "rate_agrees"]

#: Trials behind the paper's numbers (its "1000 trials"), for the paper's own sampling error.
PAPER_TRIALS = 1000


def gamma_agrees(ours: float, sem: float, sd: float, paper: float) -> bool:
    """Does a mean gamma agree with the paper's within both sampling errors (95%)?

    The paper's error is estimated from our trial SD at its PAPER_TRIALS trials:
    |ours - paper| <= 1.96 sqrt(sem^2 + sd^2 / PAPER_TRIALS).
    """
    return abs(ours - paper) <= 1.96 * (sem**2 + sd**2 / PAPER_TRIALS) ** 0.5


def rate_agrees(p: float, m: int, paper: float) -> bool:
    """Does a rate from m trials agree with the paper's (from PAPER_TRIALS) at 95%?

    Two-sample normal test with both binomial variances; two rates of exactly 0 (or
    1) agree.
    """
    var = p * (1 - p) / m + paper * (1 - paper) / PAPER_TRIALS
    if var == 0.0:
        return p == paper
    return abs(p - paper) <= 1.96 * var**0.5
