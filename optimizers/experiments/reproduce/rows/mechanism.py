"""Rows of the `topological-mechanism` part: first-contact diagnostics."""

from __future__ import annotations

from typing import Any

from optimizers.experiments.reproduce.rows.cells import Row, command_cell, pct, seed_cell

__all__ = ["rows"]


def rows(mc: dict[str, Any]) -> list[Row]:
    """The table rows of one JSON file of the target."""
    table: list[Row] = []
    study = mc["study"]
    f = mc["readings"].get("faithful")
    if f:
        gs = f["geometry_shares"]
        sg = study["geometry_shares"]
        for q, paper, ours in (
            ("FC (every-frame check)", pct(study["faithful_fc"]), pct(f["fc"])),
            (
                "median first contact [frames]",
                str(study["median_first_contact_frame"]),
                f"{f['median_first_contact_frame']}",
            ),
            (
                "first-contact geometry: oblique / head-on / overtaking / side-by-side",
                f"{pct(sg['oblique'])} / {pct(sg['head-on'])} / {pct(sg['overtaking'])} / -",
                " / ".join(
                    pct(gs[g] or 0.0) for g in ("oblique", "head-on", "overtaking", "side-by-side")
                ),
            ),
            (
                f"colliding agents with no separation {mc['lookback_frames']} frames before",
                pct(study["separation_inactive_share"]),
                pct(f["separation_inactive_share"] or 0.0),
            ),
            (
                "active separation pointing toward the partner",
                pct(study["separation_toward_partner_share"]),
                pct(f["separation_toward_partner_share"] or 0.0),
            ),
            (
                f"first-contact pairs with an agent |r0| < {mc['small_r0']} m (chance)",
                f"{pct(study['small_r0_pair_share'])} ({pct(study['small_r0_pair_chance'])})",
                f"{pct(f['small_r0_pair_share'] or 0.0)} ({pct(f['small_r0_pair_chance'])})",
            ),
            (
                "speed spread at t = 0.1, 1, 8 s",
                "10-13% for 8 s",
                ", ".join(pct(f["speed_spread_at_s"][t]) for t in ("0.1", "1", "8")),
            ),
        ):
            table.append(
                (
                    f"Topological mechanism, faithful: {q}",
                    f"study: {paper}",
                    ours,
                    str(f["trials"]),
                    seed_cell(mc, "topological/mechanism"),
                    command_cell(mc),
                )
            )
    a = mc["readings"].get("speed_rule=all_nc")
    if a:
        table.append(
            (
                "Topological mechanism, speed_rule=all_nc: speed spread at t = 0.1, 1, 8 s",
                "study: under 1% in 0.1 s",
                ", ".join(pct(a["speed_spread_at_s"][t]) for t in ("0.1", "1", "8")),
                str(a["trials"]),
                seed_cell(mc, "topological/mechanism"),
                command_cell(mc),
            )
        )
    for name, r in mc["readings"].items():
        table.append(
            (
                f"Topological mechanism, `{name}`: FC; median first contact [frames]",
                "study: single switches keep FC near 100%; the triple flies",
                f"{pct(r['fc'])}; {r['median_first_contact_frame']}",
                str(r["trials"]),
                seed_cell(mc, "topological/mechanism"),
                command_cell(mc),
            )
        )
    return table
