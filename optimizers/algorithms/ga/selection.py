"""The GA's selection step (s) of Appendix A: the elite plus roulette picks, each re-evaluated.

Ask: the elite e = argmax fitness over I (while not yet re-evaluated) and
|U| - |next U| - [e pending] roulette picks from the members still on the
wheel, P(i) = f_i / sum_j f_j on max(fitness, 0), with Goldberg's linear
scaling over the whole I when g > G/2 (s2). Each distinct genome is asked once.
Tell: the elite enters the next U iff still feasible; each feasible pick fills
a slot (with its new fitness); a member that fails its re-evaluation leaves the
wheel.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from optimizers.algorithms.ga.operators import linear_scaling, roulette_probabilities
from optimizers.algorithms.ga.state import GAState, Member

__all__ = ["ask_selection", "tell_selection"]


def ask_selection(
    s: GAState, rng: np.random.Generator, U_size: int, scaled: bool, multiple: float
) -> npt.NDArray[np.float64]:
    """The genomes to re-evaluate this round, (m, d); records them in `s.meta`.

    Args:
        s: The GA's state in phase "select".
        rng: The GA's Generator.
        U_size: |U|.
        scaled: Goldberg's scaling applies (g > G/2).
        multiple: Its C_mult.
    """
    need = U_size - len(s.next_U) - (s.elite is not None)
    fit = np.array([f for _, f in s.I])
    if scaled:
        # Goldberg's scaling over the whole I (s2), then restricted to the wheel.
        fit = linear_scaling(fit, multiple)
    picks: list[int] = []
    if need > 0 and any(s.wheel):
        p = roulette_probabilities(fit, s.wheel)
        picks = [int(i) for i in rng.choice(len(s.I), size=need, p=p)]
    # One evaluation per distinct genome: the elite first, then the picks.
    order = ([s.elite] if s.elite is not None else []) + picks
    keys: list[tuple[float, ...]] = []
    rows: list[list[float]] = []
    for i in order:
        key = tuple(s.I[i][0])
        if key not in keys:
            keys.append(key)
            rows.append(s.I[i][0])
    s.meta = {"elite": s.elite, "picks": picks}
    return np.array(rows, dtype=np.float64)


def tell_selection(
    s: GAState, members: list[Member], feasible: list[bool], U_size: int, max_rounds: int
) -> bool:
    """Fill the next U from one round's re-evaluations; True when the selection is over.

    Over: the next U is full, the rounds ran out, or the wheel is empty.
    """
    outcome = {tuple(m[0]): (m, ok) for m, ok in zip(members, feasible, strict=True)}
    elite, picks = s.meta["elite"], s.meta["picks"]
    failed: set[tuple[float, ...]] = set()
    if elite is not None:
        m, ok = outcome[tuple(s.I[elite][0])]
        if ok:
            s.next_U.append(m)
        else:
            failed.add(tuple(m[0]))
        s.elite = None
    for i in picks:
        m, ok = outcome[tuple(s.I[i][0])]
        if ok:
            if len(s.next_U) < U_size:
                s.next_U.append(m)
        else:
            failed.add(tuple(m[0]))
    # Members that collided or broke up on re-evaluation leave the wheel.
    for j, (x, _) in enumerate(s.I):
        if tuple(x) in failed:
            s.wheel[j] = False
    return len(s.next_U) >= U_size or s.round >= max_rounds or not any(s.wheel)
