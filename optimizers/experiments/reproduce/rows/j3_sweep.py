"""Rows of the `j3-sweep` target: gamma(1) and FC against J3."""

from __future__ import annotations

from typing import Any

from optimizers.experiments.reproduce.rows.cells import Row, command_cell, pm, seed_cell

__all__ = ["rows"]


def rows(js: dict[str, Any]) -> list[Row]:
    """The table rows of one JSON file of the target."""
    table: list[Row] = []
    if js:
        fc = ", ".join(f"{100 * f:.1f}" for f in js["fc"])
        table.append(
            (
                "J3 sweep (J1=1, J2=5): FC falls monotonically to 0 near J3=1.4",
                "monotone, 0 at 1.4",
                f"FC% at J3=0.2..2.0: {fc}; monotone: {js['fc_monotone_nonincreasing']}; "
                f"first 0 at {js['fc_first_zero_j3']}",
                f"{js['trials']} per J3",
                seed_cell(js, "j3-sweep/<J3>"),
                command_cell(js),
            )
        )
        k = js["j3"].index(js["gamma_peak_j3"])
        table.append(
            (
                "J3 sweep: gamma peak and where",
                "0.70 at J3 = 1.2",
                f"{pm(js['gamma_peak'], js['gamma_sem'][k])} at J3 = {js['gamma_peak_j3']}",
                f"{js['trials']} per J3",
                seed_cell(js, "j3-sweep/<J3>"),
                command_cell(js),
            )
        )
        for b, d in js.get("borders", {}).items():
            if b == js.get("border", "none"):
                continue
            table.append(
                (
                    f"J3 sweep: gamma peak and where, border {b} (same runs)",
                    "0.70 at J3 = 1.2",
                    f"{pm(d['gamma_peak'], d['gamma_peak_sem'])} at J3 = {d['gamma_peak_j3']}",
                    f"{js['trials']} per J3",
                    seed_cell(js, "j3-sweep/<J3>"),
                    command_cell(js),
                )
            )
    return table
