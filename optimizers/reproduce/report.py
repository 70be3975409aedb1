"""The paper-vs-ours table of docs/REPRODUCTION.md, built from the JSON files of a run.

    python -m optimizers.reproduce.report DIR      # prints Markdown rows

One row per number of SPEC section 7 whose target's JSON is in DIR: the
quantity, the paper's value, ours with its uncertainty (standard error of a mean
gamma; 95% Wilson interval of a rate), the trials, the seed stream and the
command that produced it (from the JSON's "meta" block). Nothing is typed by
hand, so the table cannot drift from the runs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from optimizers.reproduce.runner import TARGETS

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


def rows(out: Path) -> list[Row]:
    """The table rows from the JSON files in `out`."""
    table: list[Row] = []
    t3 = _load(out, "table3")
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
    js = _load(out, "j3_sweep")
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
    ga = _load(out, "ga")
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
    om = _load(out, "optimal_metric")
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
    tp = _load(out, "topological")
    if tp:
        for r in tp["readings"]:
            bf = r["representative"]
            extra = (
                f"; {r['representative_why']}: "
                f"J={tuple(round(v, 3) for v in r['representative_J'])} on {bf['trials']} "
                f"trials: FC {_pct(bf['fc'])}, breaking-up {_pct(bf['breakup_rate'])}, "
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
        for a in tp["ga_attempts"]:
            best = a.get("best_search_gamma")
            table.append(
                (
                    f"Topological GA on reading `{a['reading']}`",
                    "converges, gamma > 1/3 up to n = 6",
                    f"stop {a['stop']}; {a['init_feasible']} feasible of "
                    f"{a['init_evaluations']} initial draws"
                    + (f"; best search gamma {best:.3f}" if best is not None else ""),
                    "8 per evaluation",
                    f"GA seed {tp['meta']['settings']['seed']}",
                    _cmd(tp),
                )
            )
        t = tp.get("tuned")
        if not t:
            # The paper's topological numbers, each unmatched: no GA reached a flock.
            for claim, paper in (
                ("order of weights", "J2 > J3 > J4 > J1"),
                ("ranks with gamma > 1/3; anti-anisotropy", "n = 1-6; none"),
                ("R^3(n) increases monotonically", "yes"),
            ):
                table.append(
                    (
                        f"Topological, GA-tuned J: {claim}",
                        paper,
                        "not measurable: no GA found a feasible J on any reading "
                        "(see the rows above and the Topological section)",
                        "-",
                        f"GA seed {tp['meta']['settings']['seed']}",
                        _cmd(tp),
                    )
                )
        if t:
            table.append(
                (
                    f"Topological (`{t['reading']}`, GA J={tuple(round(v, 3) for v in t['J'])}): "
                    "order of weights",
                    "J2 > J3 > J4 > J1",
                    t["weight_order"],
                    "-",
                    f"GA seed {tp['meta']['settings']['seed']}",
                    _cmd(tp),
                )
            )
            table.append(
                (
                    f"Topological (`{t['reading']}`): ranks with gamma > 1/3 (by > 2 SE); gamma(1)",
                    "n <= 6",
                    f"{_ranks(t['ranks_above_isotropic'])}; gamma(1) = "
                    f"{_g(t['gamma'][0], t['gamma_sem'][0])}; FC {_pct(t['fc'], t['fc_ci95'])}",
                    str(t["trials"]),
                    _seed(tp, "topological/tuned"),
                    _cmd(tp),
                )
            )
            table.append(
                (
                    f"Topological (`{t['reading']}`): ranks with gamma < 1/3 (anti-anisotropy)",
                    "none",
                    _ranks(t["ranks_below_isotropic"]),
                    str(t["trials"]),
                    _seed(tp, "topological/tuned"),
                    _cmd(tp),
                )
            )
            table.append(
                (
                    f"Topological (`{t['reading']}`): R^3(n) increases monotonically",
                    "yes",
                    str(t["r3_monotone_increasing"]),
                    str(t["trials"]),
                    _seed(tp, "topological/tuned"),
                    _cmd(tp),
                )
            )
    st = _load(out, "structure")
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
    bb = _load(out, "border_bias")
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


def markdown(out: Path) -> str:
    """The rows as a Markdown table."""
    head = "| quantity | paper | ours | trials | seeds | command |\n|---|---|---|---|---|---|\n"
    return head + "".join("| " + " | ".join(r) + " |\n" for r in rows(out))


#: JSON stems of the targets (each module's FILE: its name with "_" for "-"), in
#: the order `reproduce all` runs them.
STEMS: tuple[str, ...] = tuple(name.replace("-", "_") for name in TARGETS)


def timings(out: Path) -> str:
    """Wall time, commit and command of every target's JSON in `out`, as Markdown."""
    lines = [
        "| target | wall time (s) | git commit | finished | command |",
        "|---|---|---|---|---|",
    ]
    total = 0.0
    for stem in STEMS:
        d = _load(out, stem)
        if d is None:
            continue
        meta = d["meta"]
        total += meta["wall_seconds"]
        lines.append(
            f"| {stem} | {meta['wall_seconds']:.0f} | {str(meta.get('git_commit'))[:7]} | "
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
    doc_path.write_text(doc, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """`python -m optimizers.reproduce.report DIR [--update DOC.md]`."""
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
        print(timings(out), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
