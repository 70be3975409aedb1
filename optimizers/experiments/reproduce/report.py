"""The paper-vs-ours table of docs/REPRODUCTION.md, built from the JSON files of a run.

    python -m optimizers.experiments.reproduce.report DIR      # prints Markdown rows

One row per number of SPEC section 7 whose target's JSON is in DIR: the
quantity, the paper's value, ours with its uncertainty (standard error of a mean
gamma; 95% Wilson interval of a rate), the trials, the seed stream and the
command that produced it (from the JSON's "meta" block). Nothing is typed by
hand, so the table cannot drift from the runs.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from optimizers.experiments.reproduce.common import STEM_SEP
from optimizers.experiments.reproduce.runner import ALL_TARGETS

Row = tuple[str, str, str, str, str, str]


def _load(out: Path, stem: str) -> dict[str, Any] | None:
    path = out / f"{stem}.json"
    return json.loads(path.read_text()) if path.is_file() else None


def _g(v: float | None, e: float | None = None) -> str:
    if v is None:
        return "n/a"
    return f"{v:.3f}" if e is None else f"{v:.3f} +- {e:.3f}"


def _pct(p: float, ci: list[float] | None = None) -> str:
    s = f"{100 * p:.2f}%"
    return s if ci is None else f"{s} [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"


def _cmd(d: dict[str, Any]) -> str:
    return f"`{d['meta']['command']}`"


def _seed(d: dict[str, Any], tag: str) -> str:
    return f"seed {d['meta']['settings']['seed']}, `{tag}`"


def _ranks(ranks: list[int]) -> str:
    if not ranks:
        return "none"
    out, start, prev = [], ranks[0], ranks[0]
    for r in [*ranks[1:], None]:
        if r is not None and r == prev + 1:
            prev = r
            continue
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
        if r is not None:
            start = prev = r
    return ", ".join(out)


def _rows_table3(t3: dict[str, Any]) -> list[Row]:
    table: list[Row] = []
    if t3:
        for case in ("crowded", "synchronized", "spread"):
            c = t3[case]
            p = c["paper"]
            table.append(
                (
                    f"Table 3 {case.capitalize()} J={tuple(c['J'])}: gamma(1) [SD]",
                    f"{p['gamma']:.3f} [{p['gamma_sd']}]",
                    f"{_g(c['gamma'], c['gamma_sem'])} [SD {c['gamma_sd']:.3f}]",
                    str(c["trials"]),
                    _seed(t3, c["seed_tag"]),
                    _cmd(t3),
                )
            )
            table.append(
                (
                    f"Table 3 {case.capitalize()}: FC",
                    _pct(p["fc"]),
                    _pct(c["fc"], c["fc_ci95"]),
                    str(c["trials"]),
                    _seed(t3, c["seed_tag"]),
                    _cmd(t3),
                )
            )
            others = {b: v for b, v in c.get("borders", {}).items() if b != c.get("border", "none")}
            if others:
                table.append(
                    (
                        f"Table 3 {case.capitalize()}: gamma(1) under other borders (same runs)",
                        f"{p['gamma']:.3f}",
                        "; ".join(
                            f"{b}: {_g(v['gamma'], v['gamma_sem'])}" for b, v in others.items()
                        ),
                        str(c["trials"]),
                        _seed(t3, c["seed_tag"]),
                        _cmd(t3),
                    )
                )
    return table


def _rows_j3(js: dict[str, Any]) -> list[Row]:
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
                _seed(js, "j3-sweep/<J3>"),
                _cmd(js),
            )
        )
        k = js["j3"].index(js["gamma_peak_j3"])
        table.append(
            (
                "J3 sweep: gamma peak and where",
                "0.70 at J3 = 1.2",
                f"{_g(js['gamma_peak'], js['gamma_sem'][k])} at J3 = {js['gamma_peak_j3']}",
                f"{js['trials']} per J3",
                _seed(js, "j3-sweep/<J3>"),
                _cmd(js),
            )
        )
        for b, d in js.get("borders", {}).items():
            if b == js.get("border", "none"):
                continue
            table.append(
                (
                    f"J3 sweep: gamma peak and where, border {b} (same runs)",
                    "0.70 at J3 = 1.2",
                    f"{_g(d['gamma_peak'], d['gamma_peak_sem'])} at J3 = {d['gamma_peak_j3']}",
                    f"{js['trials']} per J3",
                    _seed(js, "j3-sweep/<J3>"),
                    _cmd(js),
                )
            )
    return table


def _rows_ga(ga: dict[str, Any]) -> list[Row]:
    table: list[Row] = []
    if ga:
        for i, r in enumerate(ga["runs"]):
            p = ga["paper"][i] if i < len(ga["paper"]) else None
            paper = f"{p['gamma']} J={tuple(p['J'])}" if p else "-"
            if r["J"] is None:
                ours = f"no feasible result ({r['stop']})"
            else:
                h = r["heldout"]
                ours = (
                    f"best search {r['best_search_gamma']:.3f}; held-out "
                    f"{_g(h['gamma'], h['gamma_sem'])} (FC {_pct(h['fc'])}); "
                    f"J={tuple(round(v, 3) for v in r['J'])}"
                )
            table.append(
                (
                    f"GA run {i + 1} (Case {i + 1}): highest gamma, J",
                    paper,
                    ours,
                    f"8 per evaluation; {r['heldout']['trials'] if r['heldout'] else 0} held-out",
                    f"GA seed {r['seed']}",
                    _cmd(ga),
                )
            )
        firsts = [r["generations"][0]["max"] for r in ga["runs"] if r["generations"]]
        lasts = [r["generations"][-1]["max"] for r in ga["runs"] if r["generations"]]
        table.append(
            (
                "GA best-of-generation: start -> end",
                "about 0.4 -> about 0.8",
                ", ".join(f"{a:.3f} -> {b:.3f}" for a, b in zip(firsts, lasts, strict=True)),
                "8 per evaluation",
                "GA seeds " + ", ".join(str(r["seed"]) for r in ga["runs"]),
                _cmd(ga),
            )
        )
    return table


def _rows_optimal(om: dict[str, Any]) -> list[Row]:
    table: list[Row] = []
    if om:
        for key, lbl in (("paper_J", "paper's J"), ("ga_J", "our GA's J")):
            c = om.get(key)
            if not c:
                continue
            J = tuple(round(v, 3) for v in c["J"])
            table.append(
                (
                    f"Optimal metric ({lbl} {J}): argmax_n gamma(n); gamma(1)",
                    "n = 1",
                    f"n = {c['argmax_gamma_n']}; gamma(1) = {_g(c['gamma'][0], c['gamma_sem'][0])}",
                    str(c["trials"]),
                    _seed(om, "optimal-metric"),
                    _cmd(om),
                )
            )
            table.append(
                (
                    f"Optimal metric ({lbl}): ranks with gamma < 1/3 (by > 2 SE)",
                    "7 <= n <= 14",
                    _ranks(c["ranks_below_isotropic"]),
                    str(c["trials"]),
                    _seed(om, "optimal-metric"),
                    _cmd(om),
                )
            )
            table.append(
                (
                    f"Optimal metric ({lbl}) against starlings: gamma(1); ranks with "
                    "gamma > 1/3 (by > 2 SE)",
                    "starlings (not the paper's flock): gamma(1) > 0.8; n = 1-6",
                    f"{_g(c['gamma'][0], c['gamma_sem'][0])}; "
                    f"n = {_ranks(c['ranks_above_isotropic'])}",
                    str(c["trials"]),
                    _seed(om, "optimal-metric"),
                    _cmd(om),
                )
            )
            rr = c["r3_ratio_to_n1"]
            table.append(
                (
                    f"Optimal metric ({lbl}): R^3(n)/R^3(1) at n = 4, 8, 10, 25",
                    "nearly flat up to n = 8..10",
                    ", ".join(f"{rr[n - 1]:.2f}" for n in (4, 8, 10, 25) if n <= len(rr)),
                    str(c["trials"]),
                    _seed(om, "optimal-metric"),
                    _cmd(om),
                )
            )
    return table


def _rows_topological(tp: dict[str, Any]) -> list[Row]:
    table: list[Row] = []
    for r in tp["readings"]:
        bf = r["representative"]
        extra = (
            f"; {r['representative_why']}: "
            f"J={tuple(round(v, 3) for v in r['representative_J'])} on {bf['trials']} "
            f"trials: FC {_pct(bf['fc'], bf['fc_ci95'])}, breaking-up {_pct(bf['breakup_rate'])}, "
            f"gamma(1) {_g(bf['gamma'][0], bf['gamma_sem'][0])}, gamma > 1/3 at "
            f"n = {_ranks(bf['ranks_above_isotropic'])}"
        )
        table.append(
            (
                f"Topological reading `{r['reading']}`: feasible J in the survey",
                "GA optima exist (collision-free)",
                f"{r['feasible_weights']}/{r['weights']} feasible; FC {_pct(r['fc'])}, "
                f"breaking-up {_pct(r['breakup_rate'])}{extra}",
                f"{r['trials_per_weight']} per J",
                _seed(tp, "topological/survey"),
                _cmd(tp),
            )
        )
    return table


def _rows_mechanism(mc: dict[str, Any]) -> list[Row]:
    table: list[Row] = []
    study = mc["study"]
    f = mc["readings"].get("faithful")
    if f:
        gs = f["geometry_shares"]
        sg = study["geometry_shares"]
        for q, paper, ours in (
            ("FC (every-frame check)", _pct(study["faithful_fc"]), _pct(f["fc"])),
            (
                "median first contact [frames]",
                str(study["median_first_contact_frame"]),
                f"{f['median_first_contact_frame']}",
            ),
            (
                "first-contact geometry: oblique / head-on / overtaking / side-by-side",
                f"{_pct(sg['oblique'])} / {_pct(sg['head-on'])} / {_pct(sg['overtaking'])} / -",
                " / ".join(
                    _pct(gs[g] or 0.0) for g in ("oblique", "head-on", "overtaking", "side-by-side")
                ),
            ),
            (
                f"colliding agents with no separation {mc['lookback_frames']} frames before",
                _pct(study["separation_inactive_share"]),
                _pct(f["separation_inactive_share"] or 0.0),
            ),
            (
                "active separation pointing toward the partner",
                _pct(study["separation_toward_partner_share"]),
                _pct(f["separation_toward_partner_share"] or 0.0),
            ),
            (
                f"first-contact pairs with an agent |r0| < {mc['small_r0']} m (chance)",
                f"{_pct(study['small_r0_pair_share'])} ({_pct(study['small_r0_pair_chance'])})",
                f"{_pct(f['small_r0_pair_share'] or 0.0)} ({_pct(f['small_r0_pair_chance'])})",
            ),
            (
                "speed spread at t = 0.1, 1, 8 s",
                "10-13% for 8 s",
                ", ".join(_pct(f["speed_spread_at_s"][t]) for t in ("0.1", "1", "8")),
            ),
        ):
            table.append(
                (
                    f"Topological mechanism, faithful: {q}",
                    f"study: {paper}",
                    ours,
                    str(f["trials"]),
                    _seed(mc, "topological/mechanism"),
                    _cmd(mc),
                )
            )
    a = mc["readings"].get("speed_rule=all_nc")
    if a:
        table.append(
            (
                "Topological mechanism, speed_rule=all_nc: speed spread at t = 0.1, 1, 8 s",
                "study: under 1% in 0.1 s",
                ", ".join(_pct(a["speed_spread_at_s"][t]) for t in ("0.1", "1", "8")),
                str(a["trials"]),
                _seed(mc, "topological/mechanism"),
                _cmd(mc),
            )
        )
    for name, r in mc["readings"].items():
        table.append(
            (
                f"Topological mechanism, `{name}`: FC; median first contact [frames]",
                "study: single switches keep FC near 100%; the triple flies",
                f"{_pct(r['fc'])}; {r['median_first_contact_frame']}",
                str(r["trials"]),
                _seed(mc, "topological/mechanism"),
                _cmd(mc),
            )
        )
    return table


def _rows_topological_ga(tg: dict[str, Any]) -> list[Row]:
    table: list[Row] = []
    reading = ", ".join(f"{k}={v}" for k, v in tg["reading"].items())
    for r in [*tg["runs"], *tg["baselines"]]:
        name = "GA" if r["optimizer"] == "ga" else r["optimizer"]
        if r["J"] is None:
            ours = f"no feasible result ({r['stop']}); {r['episodes']} episodes"
        else:
            h = r["heldout"]
            hb = "; ".join(f"{b} {_g(v['gamma'], v['gamma_sem'])}" for b, v in h["borders"].items())
            best = r["best_search_gamma"]
            ours = (
                (f"best search {best:.3f}; " if best is not None else "")
                + f"held-out gamma(1) {hb} (FC {_pct(h['fc'])}, break-up "
                f"{_pct(h['breakup_rate'])}); J={tuple(round(v, 3) for v in r['J'])}, "
                f"{r['weight_order']}; {r['episodes']} episodes"
            )
        table.append(
            (
                f"Topological `{reading}`: {name} seed {r['seed']}",
                "J2 > J3 > J4 > J1" if name == "GA" else "-",
                ours,
                f"{r['heldout']['trials'] if r['heldout'] else 0} held-out",
                f"seed {r['seed']}",
                _cmd(tg),
            )
        )
    t = tg.get("best")
    if t:
        tag = f"Topological `{reading}`, GA optimum J={tuple(round(v, 3) for v in t['J'])}"
        seed = _seed(tg, "topological-ga/best")
        for b, c in t["borders"].items():
            table.append(
                (
                    f"{tag}: gamma(1); ranks with gamma > 1/3, < 1/3 (by > 2 SE), border {b}",
                    "n <= 6 above; none below",
                    f"{_g(c['gamma'][0], c['gamma_sem'][0])}; above n = "
                    f"{_ranks(c['ranks_above_isotropic'])}; below n = "
                    f"{_ranks(c['ranks_below_isotropic'])}",
                    str(t["trials"]),
                    seed,
                    _cmd(tg),
                )
            )
        table.append(
            (
                f"{tag}: FC; breaking-up",
                "0 (a GA optimum)",
                f"{_pct(t['fc'], t['fc_ci95'])}; {_pct(t['breakup_rate'], t['breakup_ci95'])}",
                str(t["trials"]),
                seed,
                _cmd(tg),
            )
        )
        rr = t["r3_ratio_to_n1"]
        table.append(
            (
                f"{tag}: R^3(n) increases monotonically; R^3(n)/R^3(1) at n = 4, 8, 25",
                "yes",
                f"{t['r3_monotone_increasing']}; "
                + ", ".join(f"{rr[n - 1]:.2f}" for n in (4, 8, 25) if n <= len(rr)),
                str(t["trials"]),
                seed,
                _cmd(tg),
            )
        )
        m = tg["metric_optimum"]
        table.append(
            (
                f"{tag}: Gamma(r) reaches half its maximum at r (metric optimum beside)",
                "topological: gradual from 0.4 m; metric: sudden near R0 = 1.09 m",
                f"topological {t['structure']['r_half_Gamma_max']:.2f} m; metric "
                f"{m['structure']['r_half_Gamma_max']:.2f} m",
                str(t["trials"]),
                seed,
                _cmd(tg),
            )
        )
    return table


def _rows_structure(st: dict[str, Any]) -> list[Row]:
    table: list[Row] = []
    if st:
        for key in ("metric", "topological"):
            s = st.get(key)
            if s:
                table.append(
                    (
                        f"Gamma(r) {key}: r where Gamma reaches half its maximum",
                        "metric: sudden rise near R0 = 1.09 m; topological: gradual from 0.4 m",
                        f"{s['r_half_Gamma_max']:.2f} m (R0 = {s['R0']} m)",
                        str(st["trials"]),
                        _seed(st, f"structure/{key}"),
                        _cmd(st),
                    )
                )
                a, e = s["aspect"], s["aspect_sem"]
                table.append(
                    (
                        f"Aspect ratio I1 : I2 : I3 of the {key} flock (final states)",
                        "starlings: 1 : 2.8 : 5.6",
                        f"1 : {_g(a[1], e[1])} : {_g(a[2], e[2])}",
                        str(st["trials"]),
                        _seed(st, f"structure/{key}"),
                        _cmd(st),
                    )
                )
    return table


def _rows_border_bias(bb: dict[str, Any]) -> list[Row]:
    table: list[Row] = []
    if bb:
        for h in ("shortest", "longest", "random"):
            s = bb["box"][h]
            g = s["gamma"]
            table.append(
                (
                    f"Border bias, 7:3:1 box of {bb['box_agents']}, heading {h}: "
                    f"gamma(1), gamma({len(g)})",
                    "!= 1/3" if h != "random" else "1/3",
                    f"{_g(g[0], s['gamma_sem'][0])}, {_g(g[-1], s['gamma_sem'][-1])}; "
                    f"largest deviation from 1/3: "
                    f"{s['max_abs_deviation']:.3f}",
                    str(bb["trials"]),
                    _seed(bb, f"box/{h}"),
                    _cmd(bb),
                )
            )
        for b, s in bb["ellipsoid"].items():
            g = s["gamma"]
            table.append(
                (
                    f"Border bias, ellipsoid {tuple(bb['ellipsoid_axes'])} of "
                    f"{bb['ellipsoid_agents']}, border={b}: gamma(1), gamma({len(g)})",
                    "drifts from 1/3" if b == "none" else ("1/3" if b == "sphere" else "-"),
                    f"{_g(g[0], s['gamma_sem'][0])}, {_g(g[-1], s['gamma_sem'][-1])}; "
                    f"largest deviation from 1/3: "
                    f"{s['max_abs_deviation']:.3f}",
                    str(bb["trials"]),
                    _seed(bb, "ellipsoid"),
                    _cmd(bb),
                )
            )
    return table


def _rows_topological_optima(to: dict[str, Any]) -> list[Row]:
    table: list[Row] = []
    for o in to["optima"]:
        reading = ", ".join(f"{k}={v}" for k, v in o["reading"].items())
        J = tuple(round(v, 3) for v in o["J"])
        tag = f"Topological `{reading}`, GA seed {o['seed']} optimum J={J}"
        seed = _seed(to, f"topological-optima/seed{o['seed']}")
        for start, c in o["starts"].items():
            for b, v in c["borders"].items():
                table.append(
                    (
                        f"{tag}, {start} start: gamma(1); ranks with gamma > 1/3, < 1/3 "
                        f"(by > 2 SE), border {b}",
                        "n <= 6 above; none below",
                        f"{_g(v['gamma'][0], v['gamma_sem'][0])}; above n = "
                        f"{_ranks(v['ranks_above_isotropic'])}; below n = "
                        f"{_ranks(v['ranks_below_isotropic'])}",
                        str(c["trials"]),
                        seed,
                        _cmd(to),
                    )
                )
        for r in o["readings"]:
            table.append(
                (
                    f"{tag}, {r['reading']}: FC; breaking-up",
                    "0 (a GA optimum)",
                    f"{_pct(r['fc']['rate'], r['fc']['ci95'])}; "
                    f"{_pct(r['breakup']['rate'], r['breakup']['ci95'])}",
                    str(r["trials"]),
                    seed,
                    _cmd(to),
                )
            )
        c = o["starts"]["hard-core"]
        rr = c["r3_ratio_to_n1"]
        table.append(
            (
                f"{tag}: R^3(n) increases monotonically; R^3(n)/R^3(1) at n = 4, 8, 25",
                "yes",
                f"{c['r3_monotone_increasing']}; "
                + ", ".join(f"{rr[n - 1]:.2f}" for n in (4, 8, 25) if n <= len(rr)),
                str(c["trials"]),
                seed,
                _cmd(to),
            )
        )
        m = to.get("metric_optimum")
        table.append(
            (
                f"{tag}: Gamma(r) reaches half its maximum at r"
                + (" (metric optimum beside)" if m else ""),
                "topological: gradual from 0.4 m; metric: sudden near R0 = 1.09 m",
                f"topological {c['structure']['r_half_Gamma_max']:.2f} m"
                + (f"; metric {m['structure']['r_half_Gamma_max']:.2f} m" if m else ""),
                str(c["trials"]),
                seed,
                _cmd(to),
            )
        )
    return table


def _half(c: dict[str, Any]) -> float:
    return float(c["structure"]["r_half_Gamma_max"])


def topological_optima_markdown(out: Path) -> str:
    """The GA optima of every `topological_optima*.json` in `out`, as Markdown.

    FC and breaking-up under the four readings of the starts and the event
    checks, and gamma(n) from both starts.
    """
    text = ""
    for path in files(out, "topological_optima"):
        d = json.loads(path.read_text())
        if not d["optima"]:
            continue
        names = [r["reading"] for r in d["optima"][0]["readings"]]
        text += (
            f"FC and breaking-up of each GA optimum ({path.name}; trials in brackets):\n\n"
            "| GA seed, J | " + " | ".join(names) + " |\n|---|" + "---|" * len(names) + "\n"
        )
        for o in d["optima"]:
            cells = [
                f"FC {_pct(r['fc']['rate'], r['fc']['ci95'])}; break-up "
                f"{_pct(r['breakup']['rate'], r['breakup']['ci95'])} ({r['trials']})"
                for r in o["readings"]
            ]
            text += (
                f"| {o['seed']}, {tuple(round(v, 2) for v in o['J'])} | "
                + " | ".join(cells)
                + " |\n"
            )
        text += (
            "\ngamma(n) of each GA optimum from both starts (the two event checks of one start "
            "share their runs):\n\n"
            "| GA seed, start, border | trials | gamma(1) | gamma(6) | gamma(10) | gamma(25) | "
            "ranks > 1/3 | ranks < 1/3 | R^3(n) monotone; R^3(4)/R^3(1) |\n"
            "|---|---|---|---|---|---|---|---|---|\n"
        )
        for o in d["optima"]:
            for start, c in o["starts"].items():
                rr = c["r3_ratio_to_n1"]
                for b, v in c["borders"].items():
                    g, e = v["gamma"], v["gamma_sem"]
                    cells = [_g(g[k - 1], e[k - 1]) if k <= len(g) else "-" for k in (1, 6, 10, 25)]
                    text += (
                        f"| {o['seed']}, {start}, {b} | {c['trials']} | "
                        + " | ".join(cells)
                        + f" | {_ranks(v['ranks_above_isotropic'])} | "
                        f"{_ranks(v['ranks_below_isotropic'])} | {c['r3_monotone_increasing']}; "
                        + (f"{rr[3]:.2f}" if len(rr) > 3 else "-")
                        + " |\n"
                    )
        m = d.get("metric_optimum")
        if m:
            text += (
                "\nGamma(r) at half its maximum: "
                + ", ".join(
                    f"GA seed {o['seed']} {_half(o['starts']['hard-core']):.2f} m"
                    for o in d["optima"]
                )
                + f"; metric optimum ({m['trials']} trials) {_half(m):.2f} m.\n"
            )
    return text


#: Target name -> the function that turns its JSON into table rows.
ROWS: dict[str, Callable[[dict[str, Any]], list[Row]]] = {
    "table3": _rows_table3,
    "j3-sweep": _rows_j3,
    "ga": _rows_ga,
    "optimal-metric": _rows_optimal,
    "topological": _rows_topological,
    "topological-survey": _rows_topological,
    "topological-mechanism": _rows_mechanism,
    "topological-ga": _rows_topological_ga,
    "topological-optima": _rows_topological_optima,
    "structure": _rows_structure,
    "border-bias": _rows_border_bias,
}


def files(out: Path, stem: str) -> list[Path]:
    """`<stem>.json` (default reading) first, then `<stem>__<suffix>.json` in name order."""
    first = [out / f"{stem}.json"] if (out / f"{stem}.json").is_file() else []
    return first + sorted(out.glob(f"{stem}{STEM_SEP}*.json"))


def _file_rows(target: str, path: Path) -> list[Row]:
    d = json.loads(path.read_text())
    label = d.get("reading")
    if isinstance(label, dict):
        label = ", ".join(f"{k}={v}" for k, v in label.items())
    suffix = path.stem.partition(STEM_SEP)[2]
    prefix = f"[{suffix}] " if suffix else ""
    return [(prefix + r[0], *r[1:]) for r in ROWS[target](d)]


def rows(out: Path) -> list[Row]:
    """The table rows from the JSON files in `out` (every reading's file of every target)."""
    table: list[Row] = []
    done: set[str] = set()
    for target in ALL_TARGETS:
        stem = STEMS_BY_TARGET[target]
        if stem in done:
            continue
        done.add(stem)
        for path in files(out, stem):
            table.extend(_file_rows(target, path))
    return table


HEAD = "| quantity | paper | ours | trials | seeds | command |\n|---|---|---|---|---|---|\n"


def _table(rs: list[Row]) -> str:
    return HEAD + "".join("| " + " | ".join(r) + " |\n" for r in rs)


def markdown(out: Path) -> str:
    """The rows as a Markdown table."""
    return _table(rows(out))


def target_markdown(target: str, path: Path) -> str:
    """The rows of one target's JSON file as a Markdown table (what `reproduce T` prints)."""
    return _table(_file_rows(target, path))


#: JSON stem of every target (its module's FILE: its name with "_" for "-"; the
#: survey part writes the topological target's file).
STEMS_BY_TARGET: dict[str, str] = {
    name: "topological" if name == "topological-survey" else name.replace("-", "_")
    for name in ALL_TARGETS
}
#: The distinct stems, in the order `reproduce all` runs them, then the parts.
STEMS: tuple[str, ...] = tuple(dict.fromkeys(STEMS_BY_TARGET.values()))


def timings(out: Path) -> str:
    """Wall time, commit and command of every target's JSON in `out`, as Markdown."""
    lines = [
        "| target | wall time (s) | git commit | finished | command |",
        "|---|---|---|---|---|",
    ]
    total = 0.0
    for stem in STEMS:
        for path in files(out, stem):
            meta = json.loads(path.read_text())["meta"]
            total += meta["wall_seconds"]
            lines.append(
                f"| {path.stem} | {meta['wall_seconds']:.0f} | {str(meta.get('git_commit'))[:7]} | "
                f"{meta.get('finished', '')} | `{meta['command']}` |"
            )
    lines.append(f"| sum | {total:.0f} ({total / 3600:.2f} h) | | | |")
    return "\n".join(lines) + "\n"


def splice(doc: str, name: str, text: str) -> str:
    """Replace the text between `<!-- name:begin -->` and `<!-- name:end -->`.

    Raises:
        ValueError: If the markers are missing or out of order.
    """
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    i, j = doc.find(begin), doc.find(end)
    if i < 0 or j < i:
        raise ValueError(f"markers {begin} ... {end} not found in order")
    return doc[: i + len(begin)] + "\n" + text + doc[j:]


def update(doc_path: Path, out: Path) -> None:
    """Rewrite the results and timing tables of a Markdown file from the JSON of `out`."""
    doc = doc_path.read_text(encoding="utf-8")
    doc = splice(doc, "results-table", markdown(out))
    doc = splice(doc, "timings", timings(out))
    if "<!-- readings-table:begin -->" in doc:
        doc = splice(doc, "readings-table", readings_markdown(out))
    if "<!-- topological-ga:begin -->" in doc:
        doc = splice(doc, "topological-ga", topological_ga_markdown(out))
    if "<!-- topological-optima:begin -->" in doc:
        doc = splice(doc, "topological-optima", topological_optima_markdown(out))
    doc_path.write_text(doc, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """`python -m optimizers.experiments.reproduce.report DIR [--update DOC.md]`."""
    import argparse

    p = argparse.ArgumentParser(description="Paper-versus-ours table from reproduce JSON files.")
    p.add_argument("out", nargs="?", default="reproduce_out", help="directory of the JSON files")
    p.add_argument("--update", default=None, help="Markdown file whose marked tables to rewrite")
    args = p.parse_args(argv)
    out = Path(args.out)
    if args.update:
        update(Path(args.update), out)
    else:
        print(markdown(out), end="")
        print()
        print(readings_markdown(out), end="")
        print()
        print(timings(out), end="")
    return 0


# --------------------------------------------------------------------------- readings side by side

#: Trials behind the paper's numbers (its "1000 trials"), for the paper's own sampling error.
PAPER_TRIALS = 1000

#: The readings compared side by side: (column label, file-stem suffix).
READINGS: tuple[tuple[str, str], ...] = (("SPEC", ""), ("paper", "reading-paper"))


def _load_suffix(out: Path, stem: str, suffix: str) -> dict[str, Any] | None:
    return _load(out, f"{stem}{STEM_SEP}{suffix}" if suffix else stem)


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


def readings_rows(out: Path) -> list[tuple[str, ...]]:
    """Rows of the side-by-side table: quantity, paper, one cell per reading, verdict."""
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
            cells.append(f"{_pct(c['fc'], c['fc_ci95'])}{' *' if ok else ''} ({c['trials']})")
        table.append(
            (
                f"Table 3 {case.capitalize()}: FC [95% CI]",
                _pct(p["fc"]),
                *cells,
                _verdict(hits, n),
            )
        )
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
                        txt = _ranks(below)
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


def topological_ga_markdown(out: Path) -> str:
    """Runs of every `topological_ga*.json` in `out` and their optimum, as Markdown."""
    lines = [
        "| file | optimiser | seed | episodes | best search gamma(1) | held-out gamma(1) "
        "(border: value +- SE) | held-out FC; break-up | J (max 1) | order |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    optima = []
    for path in files(out, "topological_ga"):
        d = json.loads(path.read_text())
        for r in [*d["runs"], *d["baselines"]]:
            h = r["heldout"]
            best = r["best_search_gamma"]
            lines.append(
                f"| {path.name} | {r['optimizer']} | {r['seed']} | {r['episodes']} | "
                + (f"{best:.3f}" if best is not None else "none feasible")
                + " | "
                + (
                    "; ".join(
                        f"{b}: {_g(v['gamma'], v['gamma_sem'])}" for b, v in h["borders"].items()
                    )
                    if h
                    else "-"
                )
                + " | "
                + (f"{_pct(h['fc'])}; {_pct(h['breakup_rate'])} ({h['trials']})" if h else "-")
                + " | "
                + (str(tuple(round(v, 3) for v in r["J"])) if r["J"] else "-")
                + f" | {r.get('weight_order', '-')} |"
            )
        if d.get("best"):
            optima.append((path, d))
    text = "\n".join(lines) + "\n"
    for path, d in optima:
        t, m = d["best"], d["metric_optimum"]
        text += (
            f"\nOptimum of {path.name} (GA seed {t['seed']}, J = "
            f"{tuple(round(v, 3) for v in t['J'])}, {t['weight_order']}) on {t['trials']} fresh "
            f"trials: FC {_pct(t['fc'], t['fc_ci95'])}, breaking-up "
            f"{_pct(t['breakup_rate'], t['breakup_ci95'])}, R^3(n) monotone "
            f"{t['r3_monotone_increasing']}, Gamma(r) at half its maximum at "
            f"{t['structure']['r_half_Gamma_max']:.2f} m (metric optimum, {m['trials']} trials: "
            f"{m['structure']['r_half_Gamma_max']:.2f} m).\n\n"
            "| border | gamma(1) | gamma(6) | gamma(10) | gamma(25) | ranks > 1/3 | ranks < 1/3 |\n"
            "|---|---|---|---|---|---|---|\n"
        )
        for lbl, c in (("topological", t), ("metric optimum", m)):
            for b, v in c["borders"].items():
                g, e = v["gamma"], v["gamma_sem"]
                cells = [_g(g[k - 1], e[k - 1]) if k <= len(g) else "-" for k in (1, 6, 10, 25)]
                text += (
                    f"| {lbl}, {b} | "
                    + " | ".join(cells)
                    + f" | {_ranks(v['ranks_above_isotropic'])}"
                    f" | {_ranks(v['ranks_below_isotropic'])} |\n"
                )
    return text


if __name__ == "__main__":
    sys.exit(main())
