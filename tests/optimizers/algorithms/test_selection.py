"""The GA's selection step: roulette picks in proportion to (scaled) fitness."""

from __future__ import annotations

import numpy as np
import pytest

from optimizers import GA
from optimizers.algorithms.ga.operators import linear_scaling
from optimizers.algorithms.ga.selection import ask_selection
from tests.optimizers.algorithms.test_ga import run_until, smooth


def select_picks(ga: GA, n_rounds: int) -> np.ndarray:
    """Roulette picks of `n_rounds` selection asks from the same state."""
    state = ga.state_dict()
    counts = np.zeros(len(ga.state.I))
    for _ in range(n_rounds):
        ask_selection(ga.state, ga.rng, ga.U_size, ga.generation > ga.G / 2, 2.0)
        for i in ga.state.meta["picks"]:
            counts[i] += 1
    ga.load_state_dict(state)
    return counts


@pytest.mark.parametrize("generation", [12, 13])
def test_roulette_selection_is_proportional_to_fitness(generation: int) -> None:
    ga = GA(3, seed=0, generations=25)
    run_until(ga, smooth, "select", 1)
    # A narrow spread, as late in a run: the scaling (max -> 2 x mean) matters there.
    fit = np.array([0.60, 0.61, 0.62, 0.62, 0.63, 0.63, 0.64, 0.65, 0.66, 0.80, 0.70, 0.68])
    ga.state.I = [([0.001 * (i + 1)] * 3, float(f)) for i, f in enumerate(fit)]
    ga.state.wheel = [True] * len(fit)
    ga.state.elite = int(np.argmax(fit))
    ga.generation = generation  # roulette on raw fitness for g <= G/2, scaled for g > G/2
    counts = select_picks(ga, 3000)  # 3000 x 9 picks
    freq = counts / counts.sum()
    p = fit / fit.sum() if generation <= 12 else linear_scaling(fit) / linear_scaling(fit).sum()
    # Tolerance: 4 binomial standard errors of each share.
    se = np.sqrt(p * (1 - p) / counts.sum())
    assert np.all(np.abs(freq - p) < 4 * se + 1e-12), (freq, p)
    if generation == 13:
        raw = fit / fit.sum()
        assert np.abs(freq - raw).max() > 0.03  # the scaling really changed the wheel
