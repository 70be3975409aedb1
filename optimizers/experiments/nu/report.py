"""Markdown tables of nu runs for docs/BEYOND.md, read from their nu.json.

    python -m optimizers.experiments.nu.report DIR [DIR ...]

prints, per run, the headline row (feasible fraction with its Wilson interval,
gamma_c per resolution with the three bootstrap intervals) and the trials study
(T' = 4, 8, 16, 32 on the same J and seeds), so the numbers in the docs are
copied from the runs, not retyped.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["headline", "main", "trials_table"]


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def _ci(b: dict[str, Any]) -> str:
    if b.get("ci_low") is None:
        return "-"
    return f"[{b['ci_low']:.3f}, {b['ci_high']:.3f}]"


def _gc(v: dict[str, Any], M: int) -> str:
    if not v["resolvable"]:
        return f"not resolved (r M = {v['resolution'] * M:.2g} < 1)"
    if v["value"] is None:
        return "undefined (too few feasible J)"
    return f"{v['value']:.3f}"


def headline(nu: dict[str, Any]) -> list[str]:
    """Markdown lines: the run's feasible fraction and gamma_c with every interval."""
    c, a, m = nu["config"], nu["analysis"], nu["meta"]
    f = a["feasible"]
    kw = ", ".join(f"{k}={v}" for k, v in c["env_kwargs"].items()) or "-"
    lines = [
        f"`{m['command']}`: {c['env_id']} ({kw}), support {c['support']}, "
        f"M = {a['M']}"
        + ("" if m.get("complete", True) else f" (PARTIAL: {a['M']} of {c['samples']} recorded)")
        + f", T = {a['T']}, seed {c['seed']}; {m['episodes']} episodes; "
        + "; ".join(
            f"a session simulated {x['episodes_simulated']} in {x['wall_seconds']:.0f} s "
            f"(1-min load average {x['loadavg_start'][0]:.1f} at its start, "
            f"{x['loadavg_end'][0]:.1f} at its end)"
            for x in m.get("sessions", [])
        ),
        "",
        f"- feasible: {f['count']}/{f['trials']} = {_pct(f['p'])} "
        f"(Wilson 95% [{_pct(f['ci_low'])}, {_pct(f['ci_high'])}])",
    ]
    fg = a["feasible_gamma"]
    if fg["mean"] is not None:
        lines.append(
            f"- gamma(1) over the feasible J: mean {fg['mean']:.3f}, SD {fg['sd'] or 0:.3f}, "
            f"max {fg['max']:.3f}"
        )
    lines += [
        "",
        "| resolution r | gamma_c | 95% bootstrap over J | 95% over trials (bias) | 95% both |",
        "|---|---|---|---|---|",
    ]
    for v in a["gamma_c"].values():
        bt = v["bootstrap_trials"]
        bias = (
            f" ({bt['mean'] - v['value']:+.3f})"
            if v["value"] is not None and bt.get("mean") is not None
            else ""
        )
        lines.append(
            f"| {v['resolution']:g} | {_gc(v, a['M'])} | {_ci(v['bootstrap_j'])} | "
            f"{_ci(bt)}{bias} | {_ci(v['bootstrap_both'])} |"
        )
    sup = a.get("supports")
    if sup:
        lines += [
            "",
            "| measure (re-weighted) | feasible | ESS | gamma_c per r |",
            "|---|---|---|---|",
        ]
        for name, s in sup.items():
            g = ", ".join(
                f"{float(r):g}: {'-' if x is None else f'{x:.3f}'}" for r, x in s["gamma_c"].items()
            )
            lines.append(f"| {name} | {_pct(s['feasible'])} | {s['ess']:.0f} | {g} |")
    return lines


def trials_table(nu: dict[str, Any]) -> list[str]:
    """Markdown lines: the statistics on the first T' trials of the same J."""
    a = nu["analysis"]
    keys = list(a["gamma_c"])
    head = " | ".join(f"gamma_c(r = {float(k):g}) [95% both]" for k in keys)
    lines = [
        f"| T' | feasible (Wilson 95%) | {head} | clean on T', fail later (of T = {a['T']}) |",
        "|---|---|" + "---|" * len(keys) + "---|",
    ]
    for row in a["by_trials"]:
        f = row["feasible"]
        cells = []
        for k in keys:
            v = row["gamma_c"][k]
            cells.append(f"{_gc(v, a['M'])} {_ci(v['bootstrap_both'])}")
        late = row["late_failure"]
        lf = (
            "-"
            if late is None
            else f"{late['fail_later']}/{late['clean_on_prefix']}"
            + ("" if late["share"] is None else f" = {_pct(late['share'])}")
        )
        lines.append(
            f"| {row['trials']} | {_pct(f['p'])} [{_pct(f['ci_low'])}, {_pct(f['ci_high'])}] | "
            + " | ".join(cells)
            + f" | {lf} |"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    """Print the tables of the given run directories."""
    for d in argv if argv is not None else sys.argv[1:]:
        nu = json.loads((Path(d) / "nu.json").read_text(encoding="utf-8"))
        print(f"### {d}\n")
        print("\n".join(headline(nu)))
        print()
        print("\n".join(trials_table(nu)))
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
