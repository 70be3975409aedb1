"""The metric numbers under the SPEC and the paper reading side by side, with a verdict each."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from optimizers.experiments.reproduce.rows.agreement import PAPER_TRIALS, gamma_agrees, rate_agrees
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


class _Verdicts:
    """One row of the side-by-side table: a cell per reading and who agrees with the paper."""

    def __init__(self) -> None:
        self.cells: list[str] = []
        self.hits: list[str] = []
        self.judged = 0

    def present(self, by_reading: dict[str, Any]) -> Iterator[tuple[str, Any]]:
        """(label, data) of every reading that ran; a "-" cell for the others, in order."""
        for lbl, d in by_reading.items():
            if d:
                yield lbl, d
            else:
                self.cells.append("-")

    def judge(self, ok: bool, who: str) -> str:
        """Count one comparison with the paper; " *" if it agrees."""
        self.judged += 1
        if ok:
            self.hits.append(who)
        return " *" if ok else ""

    def row(self, quantity: str, paper: str, rule: str = "") -> tuple[str, ...]:
        """(quantity, paper, a cell per reading, verdict)."""
        if not self.judged:
            verdict = "not run"
        elif self.hits:
            verdict = "agrees: " + ", ".join(self.hits)
        else:
            verdict = "neither reading agrees"
        return (quantity, paper, *self.cells, verdict + rule)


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
        v = _Verdicts()
        for lbl, d in v.present(t3):
            c = d[case]
            parts = [
                f"{b} {x['gamma']:.3f} +- {x['gamma_sem']:.3f}"
                + v.judge(
                    gamma_agrees(x["gamma"], x["gamma_sem"], x["gamma_sd_trials"], p["gamma"]),
                    f"{lbl}/{b}",
                )
                for b, x in _by_border(c).items()
            ]
            v.cells.append("; ".join(parts) + f" [SD {c['gamma_sd']:.3f}]")
        name = f"Table 3 {case.capitalize()}"
        table.append(v.row(f"{name}: gamma(1) [SD]", f"{p['gamma']:.3f} [{p['gamma_sd']}]"))
        v = _Verdicts()
        for lbl, d in v.present(t3):
            c = d[case]
            mark = v.judge(rate_agrees(c["fc"], c["trials"], p["fc"]), lbl)
            v.cells.append(f"{pct(c['fc'], c['fc_ci95'])}{mark} ({c['trials']})")
        table.append(v.row(f"{name}: FC [95% CI]", pct(p["fc"])))
    return table


def _j3_sweep(out: Path) -> list[tuple[str, ...]]:
    """The J3 sweep: the gamma(1) peak and the FC curve under each reading."""
    js = {lbl: _load_suffix(out, "j3_sweep", sfx) for lbl, sfx in READINGS}
    if not any(js.values()):
        return []
    peak = _Verdicts()
    for lbl, d in peak.present(js):
        parts = []
        for b, x in _by_border(d).items():
            k = d["j3"].index(x["gamma_peak_j3"])
            ok = abs(x["gamma_peak"] - 0.70) <= 1.96 * x["gamma_sem"][k] * 2**0.5 and (
                abs(x["gamma_peak_j3"] - 1.2) <= 0.2
            )
            parts.append(
                f"{b} {x['gamma_peak']:.3f} +- {x['gamma_sem'][k]:.3f} at "
                f"{x['gamma_peak_j3']}{peak.judge(ok, f'{lbl}/{b}')}"
            )
        peak.cells.append("; ".join(parts) + f" ({d['trials']} per J3)")
    fcs = _Verdicts()
    for lbl, d in fcs.present(js):
        ok = d["fc_monotone_nonincreasing"] and d["fc_first_zero_j3"] in (1.2, 1.4, 1.6)
        fc = ", ".join(f"{100 * f:.1f}" for f in d["fc"])
        fcs.cells.append(
            f"FC% {fc}; first 0 at {d['fc_first_zero_j3']}; monotone "
            f"{d['fc_monotone_nonincreasing']}{fcs.judge(ok, lbl)}"
        )
    return [
        peak.row("J3 sweep: gamma(1) peak, at J3", "about 0.70 at 1.2"),
        fcs.row("J3 sweep: FC at J3 = 0.2..2.0", "falls monotonically to 0 near 1.4"),
    ]


def _ga(out: Path) -> list[tuple[str, ...]]:
    """The metric GA: each run's best search fitness, held-out gamma(1) and J."""
    ga = {lbl: _ga_runs(out, sfx) for lbl, sfx in READINGS}
    if not any(ga.values()):
        return []
    v = _Verdicts()
    for lbl, runs in v.present(ga):
        parts = []
        for r in runs:
            if r["J"] is None:
                parts.append(f"seed {r['seed']}: none feasible")
                continue
            mark = v.judge(abs(r["best_search_gamma"] - 0.796) <= 0.02, f"{lbl}/seed {r['seed']}")
            hb = ", ".join(f"{b} {x['gamma']:.3f}" for b, x in _by_border(r["heldout"]).items())
            parts.append(
                f"seed {r['seed']} (fitness {r.get('fitness_border', 'none')}): best "
                f"{r['best_search_gamma']:.3f}{mark}, held-out {hb}, "
                f"J = {tuple(round(x, 2) for x in r['J'])}"
            )
        v.cells.append("; ".join(parts))
    return [
        v.row(
            "GA: best search fitness; held-out gamma(1); J (max 1)",
            "0.795, 0.797, 0.797; J = (0.27, 0.64, 1), (0.23, 0.70, 1), (0.19, 0.90, 1)",
            " (rule: best search within 0.02 of 0.796)",
        )
    ]


def _optimal_cell(q: str, x: dict[str, Any]) -> tuple[bool, str]:
    """Does one border's result of the paper's J agree on quantity q, and its text."""
    if q == "gamma(1)":
        ok = gamma_agrees(x["gamma"][0], x["gamma_sem"][0], x["gamma_sd_trials"][0], 0.797)
        return ok, f"{x['gamma'][0]:.3f} +- {x['gamma_sem'][0]:.3f}"
    below = x["ranks_below_isotropic"]
    run = _first_run(below)
    ok = run is not None and abs(run[0] - 7) <= 1 and abs(run[1] - 14) <= 1
    return ok, rank_list(below)


def _optimal_metric(out: Path) -> list[tuple[str, ...]]:
    """The optimal metric flock (the paper's J): gamma(1), the ranks below 1/3, R^3(n)."""
    om = {lbl: _load_suffix(out, "optimal_metric", sfx) for lbl, sfx in READINGS}
    if not any(om.values()):
        return []
    table: list[tuple[str, ...]] = []
    for q, paper in (("gamma(1)", 0.797), ("ranks with gamma < 1/3 (by > 2 SE)", "7-14")):
        v = _Verdicts()
        for lbl, d in v.present(om):
            parts = []
            for b, x in _by_border(d["paper_J"]).items():
                ok, txt = _optimal_cell(q, x)
                parts.append(f"{b} {txt}{v.judge(ok, f'{lbl}/{b}')}")
            v.cells.append("; ".join(parts) + f" ({d['paper_J']['trials']})")
        rule = "" if q == "gamma(1)" else " (rule: first run of ranks starts and ends within 1)"
        table.append(v.row(f"Optimal metric flock (paper's J): {q}", str(paper), rule))
    r3 = _Verdicts()
    for _lbl, d in r3.present(om):
        rr = d["paper_J"]["r3_ratio_to_n1"]
        r3.cells.append(", ".join(f"{rr[k - 1]:.2f}" for k in (4, 8, 10, 25) if k <= len(rr)))
    table.append(
        (
            "Optimal metric flock: R^3(n)/R^3(1) at n = 4, 8, 10, 25",
            "nearly flat up to n = 8..10",
            *r3.cells,
            "see the discussion",  # no rule: a shape, judged in the text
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
