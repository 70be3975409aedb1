"""The metric numbers under the SPEC and the paper reading side by side, with a verdict each."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from optimizers.experiments.reproduce.rows.cells import files, load, pct, rank_list
from optimizers.experiments.reproduce.settings import STEM_SEP

__all__ = [
    "PAPER_TRIALS",
    "READINGS",
    "gamma_agrees",
    "rate_agrees",
    "readings_markdown",
    "readings_rows",
]


#: Trials behind the paper's numbers (its "1000 trials"), for the paper's own sampling error.
PAPER_TRIALS = 1000


#: The readings compared side by side: (column label, file-stem suffix).
READINGS: tuple[tuple[str, str], ...] = (("SPEC", ""), ("paper", "reading-paper"))


def _load_suffix(out: Path, stem: str, suffix: str) -> dict[str, Any] | None:
    return load(out, f"{stem}{STEM_SEP}{suffix}" if suffix else stem)


def _ga_runs(out: Path, suffix: str) -> list[dict[str, Any]]:
    """The metric GA runs of one reading: its ga file, then its tagged files (other seeds).

    A reading's tagged files are `ga__<suffix>_<tag>.json` (e.g. ga__reading-paper_seed1);
    the SPEC reading (no suffix) has `ga__<tag>.json` with no env kwargs in the name.
    Runs are listed by seed, the first file holding a seed wins.
    """
    paths = files(out, "ga")
    if suffix:
        paths = [p for p in paths if p.stem.partition(STEM_SEP)[2].split("_")[0] == suffix]
    else:
        paths = [p for p in paths if "reading-" not in p.stem]
    seen: dict[int, dict[str, Any]] = {}
    for p in paths:
        for r in json.loads(p.read_text())["runs"]:
            seen.setdefault(int(r["seed"]), r)
    return [seen[k] for k in sorted(seen)]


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


def _verdict(hits: list[str], cells: int) -> str:
    if not cells:
        return "not run"
    return ("agrees: " + ", ".join(hits)) if hits else "neither reading agrees"


def _by_border(d: dict[str, Any]) -> dict[str, Any]:
    """A result's per-border entries; files written before borders existed hold "none" only."""
    return d.get("borders") or {d.get("border", "none"): d}


def _first_run(ranks: list[int]) -> tuple[int, int] | None:
    """(first, last) of the first run of consecutive ranks, None if empty."""
    if not ranks:
        return None
    end = ranks[0]
    for r in ranks[1:]:
        if r != end + 1:
            break
        end = r
    return ranks[0], end


def _table3(out: Path) -> list[tuple[str, ...]]:
    """Table 3: gamma(1) and FC of the three cases under each reading."""
    table: list[tuple[str, ...]] = []
    t3 = {lbl: _load_suffix(out, "table3", sfx) for lbl, sfx in READINGS}
    for case in ("crowded", "synchronized", "spread"):
        p = next((d[case]["paper"] for d in t3.values() if d), None)
        if p is None:
            break
        cells, hits, n = [], [], 0
        for lbl, d in t3.items():
            if not d:
                cells.append("-")
                continue
            c = d[case]
            parts = []
            for b, v in _by_border(c).items():
                n += 1
                ok = gamma_agrees(v["gamma"], v["gamma_sem"], v["gamma_sd_trials"], p["gamma"])
                if ok:
                    hits.append(f"{lbl}/{b}")
                parts.append(f"{b} {v['gamma']:.3f} +- {v['gamma_sem']:.3f}{' *' if ok else ''}")
            cells.append("; ".join(parts) + f" [SD {c['gamma_sd']:.3f}]")
        table.append(
            (
                f"Table 3 {case.capitalize()}: gamma(1) [SD]",
                f"{p['gamma']:.3f} [{p['gamma_sd']}]",
                *cells,
                _verdict(hits, n),
            )
        )
        cells, hits, n = [], [], 0
        for lbl, d in t3.items():
            if not d:
                cells.append("-")
                continue
            c = d[case]
            n += 1
            ok = rate_agrees(c["fc"], c["trials"], p["fc"])
            if ok:
                hits.append(lbl)
            cells.append(f"{pct(c['fc'], c['fc_ci95'])}{' *' if ok else ''} ({c['trials']})")
        table.append(
            (
                f"Table 3 {case.capitalize()}: FC [95% CI]",
                pct(p["fc"]),
                *cells,
                _verdict(hits, n),
            )
        )
    return table


def _j3_sweep(out: Path) -> list[tuple[str, ...]]:
    """The J3 sweep: the gamma(1) peak and the FC curve under each reading."""
    table: list[tuple[str, ...]] = []
    js = {lbl: _load_suffix(out, "j3_sweep", sfx) for lbl, sfx in READINGS}
    if any(js.values()):
        cells, hits, n = [], [], 0
        for lbl, d in js.items():
            if not d:
                cells.append("-")
                continue
            parts = []
            for b, v in _by_border(d).items():
                n += 1
                k = d["j3"].index(v["gamma_peak_j3"])
                ok = abs(v["gamma_peak"] - 0.70) <= 1.96 * v["gamma_sem"][k] * 2**0.5 and (
                    abs(v["gamma_peak_j3"] - 1.2) <= 0.2
                )
                if ok:
                    hits.append(f"{lbl}/{b}")
                parts.append(
                    f"{b} {v['gamma_peak']:.3f} +- {v['gamma_sem'][k]:.3f} at "
                    f"{v['gamma_peak_j3']}{' *' if ok else ''}"
                )
            cells.append("; ".join(parts) + f" ({d['trials']} per J3)")
        table.append(
            (
                "J3 sweep: gamma(1) peak, at J3",
                "about 0.70 at 1.2",
                *cells,
                _verdict(hits, n),
            )
        )
        cells, hits, n = [], [], 0
        for lbl, d in js.items():
            if not d:
                cells.append("-")
                continue
            n += 1
            ok = d["fc_monotone_nonincreasing"] and d["fc_first_zero_j3"] in (
                1.2,
                1.4,
                1.6,
            )
            if ok:
                hits.append(lbl)
            fc = ", ".join(f"{100 * f:.1f}" for f in d["fc"])
            cells.append(
                f"FC% {fc}; first 0 at {d['fc_first_zero_j3']}; monotone "
                f"{d['fc_monotone_nonincreasing']}{' *' if ok else ''}"
            )
        table.append(
            (
                "J3 sweep: FC at J3 = 0.2..2.0",
                "falls monotonically to 0 near 1.4",
                *cells,
                _verdict(hits, n),
            )
        )
    return table


def _ga(out: Path) -> list[tuple[str, ...]]:
    """The metric GA: each run's best search fitness, held-out gamma(1) and J."""
    table: list[tuple[str, ...]] = []
    ga = {lbl: _ga_runs(out, sfx) for lbl, sfx in READINGS}
    if any(ga.values()):
        cells, hits, n = [], [], 0
        for lbl, d in ga.items():
            if not d:
                cells.append("-")
                continue
            parts = []
            for r in d:
                if r["J"] is None:
                    parts.append(f"seed {r['seed']}: none feasible")
                    continue
                n += 1
                h = r["heldout"]
                ok = abs(r["best_search_gamma"] - 0.796) <= 0.02
                if ok:
                    hits.append(f"{lbl}/seed {r['seed']}")
                hb = ", ".join(f"{b} {v['gamma']:.3f}" for b, v in _by_border(h).items())
                parts.append(
                    f"seed {r['seed']} (fitness {r.get('fitness_border', 'none')}): best "
                    f"{r['best_search_gamma']:.3f}{' *' if ok else ''}, held-out {hb}, "
                    f"J = {tuple(round(v, 2) for v in r['J'])}"
                )
            cells.append("; ".join(parts))
        table.append(
            (
                "GA: best search fitness; held-out gamma(1); J (max 1)",
                "0.795, 0.797, 0.797; J = (0.27, 0.64, 1), (0.23, 0.70, 1), (0.19, 0.90, 1)",
                *cells,
                _verdict(hits, n) + " (rule: best search within 0.02 of 0.796)",
            )
        )
    return table


def _optimal_metric(out: Path) -> list[tuple[str, ...]]:
    """The optimal metric flock (the paper's J): gamma(1), the ranks below 1/3, R^3(n)."""
    table: list[tuple[str, ...]] = []
    om = {lbl: _load_suffix(out, "optimal_metric", sfx) for lbl, sfx in READINGS}
    if any(om.values()):
        for q, paper in (
            ("gamma(1)", 0.797),
            ("ranks with gamma < 1/3 (by > 2 SE)", "7-14"),
        ):
            cells, hits, n = [], [], 0
            for lbl, d in om.items():
                if not d:
                    cells.append("-")
                    continue
                parts = []
                for b, v in _by_border(d["paper_J"]).items():
                    n += 1
                    if q == "gamma(1)":
                        ok = gamma_agrees(
                            v["gamma"][0],
                            v["gamma_sem"][0],
                            v["gamma_sd_trials"][0],
                            0.797,
                        )
                        txt = f"{v['gamma'][0]:.3f} +- {v['gamma_sem'][0]:.3f}"
                    else:
                        below = v["ranks_below_isotropic"]
                        run = _first_run(below)
                        ok = run is not None and abs(run[0] - 7) <= 1 and abs(run[1] - 14) <= 1
                        txt = rank_list(below)
                    if ok:
                        hits.append(f"{lbl}/{b}")
                    parts.append(f"{b} {txt}{' *' if ok else ''}")
                cells.append("; ".join(parts) + f" ({d['paper_J']['trials']})")
            rule = "" if q == "gamma(1)" else " (rule: first run of ranks starts and ends within 1)"
            table.append(
                (
                    f"Optimal metric flock (paper's J): {q}",
                    str(paper),
                    *cells,
                    _verdict(hits, n) + rule,
                )
            )
        cells = []
        for _lbl, d in om.items():
            if not d:
                cells.append("-")
                continue
            rr = d["paper_J"]["r3_ratio_to_n1"]
            cells.append(", ".join(f"{rr[k - 1]:.2f}" for k in (4, 8, 10, 25) if k <= len(rr)))
        table.append(
            (
                "Optimal metric flock: R^3(n)/R^3(1) at n = 4, 8, 10, 25",
                "nearly flat up to n = 8..10",
                *cells,
                "see the discussion",
            )
        )
    return table


def readings_rows(out: Path) -> list[tuple[str, ...]]:
    """Rows of the side-by-side table: quantity, paper, one cell per reading, verdict."""
    return [*_table3(out), *_j3_sweep(out), *_ga(out), *_optimal_metric(out)]


def readings_markdown(out: Path) -> str:
    """The side-by-side table of the metric numbers under the SPEC and the paper reading."""
    labels = [f"{lbl} reading" for lbl, _ in READINGS]
    head = (
        "| quantity | paper | "
        + " | ".join(labels)
        + " | verdict |\n|"
        + "---|" * (len(labels) + 3)
        + "\n"
    )
    return head + "".join("| " + " | ".join(r) + " |\n" for r in readings_rows(out))
