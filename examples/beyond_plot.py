"""Figures of docs/BEYOND.md's searches: the gamma(1)-FC trade-off and gamma(n) curves.

    # gamma(1) against FC, one point per (setting, J) of examples/beyond_scan.py
    python examples/beyond_plot.py tradeoff runs/beyond/screen1.jsonl \\
        --out docs/figures/beyond/tradeoff.png
    # gamma(n) of several `flock-opt evaluate` outputs (evaluate.json), 95% bands
    python examples/beyond_plot.py gamma-n runs/a/evaluate.json:label-a \\
        runs/b/evaluate.json:label-b --out docs/figures/beyond/gamma_n.png
    # collision-free points only: gamma(1) against the range n* of gamma(n) > 1/3
    python examples/beyond_plot.py shape runs/beyond/screen*.jsonl \\
        --out docs/figures/beyond/shape.png
    # the same files as markdown table rows (FC, gamma at chosen n, ranks vs 1/3)
    python examples/beyond_plot.py summary runs/a/evaluate.json:label-a ...

Only reads JSON written by the project's commands; simulates nothing.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from optimizers.evaluation.stats import wilson_rate
from optimizers.experiments.reproduce.rows.cells import rank_list


def _records(paths: list[Path]) -> list[dict[str, Any]]:
    out = []
    for p in paths:
        for line in p.read_text(encoding="utf-8").splitlines():
            if line.strip():
                out.append(json.loads(line))
    return out


def _knob(setting: dict[str, Any]) -> str:
    return ",".join(sorted(setting)) if setting else "base"


def _knob_colours(recs: list[dict[str, Any]]) -> dict[str, str]:
    """One colour per knob (the set of settings changed), in name order."""
    return {k: f"C{i}" for i, k in enumerate(sorted({_knob(r["setting"]) for r in recs}))}


def _axes(figsize: tuple[float, float]) -> tuple[Figure, Axes]:
    """A figure with one axes (no pyplot state, no backend: it is only saved)."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots()


def _save(fig: Figure, ax: Axes, out: Path, title: str, **legend: Any) -> None:
    """Title, legend (fontsize 7 unless given) and the PNG at 130 dpi."""
    ax.set_title(title, fontsize=9)
    ax.legend(**{"fontsize": 7, **legend})
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=130)


def tradeoff(paths: list[Path], out: Path, title: str) -> None:
    """gamma(1) +- 1.96 SE against FC (Wilson 95%) per (setting, J); colour = knob."""
    recs = _records(paths)
    colours = _knob_colours(recs)
    Js = sorted({tuple(round(v, 3) for v in r["J"]) for r in recs})
    markers = dict(zip(Js, "osD^v<>ph*", strict=False))
    fig, ax = _axes((8, 5.5))
    for r in recs:
        fc = r["fc"]
        g, se = r["gamma"][0], r["gamma_sem"][0]
        J = tuple(round(v, 3) for v in r["J"])
        ax.errorbar(
            100 * fc["p"],
            g,
            yerr=1.96 * se,
            xerr=[[100 * (fc["p"] - fc["ci_low"])], [100 * (fc["ci_high"] - fc["p"])]],
            fmt=markers.get(J, "o"),
            color=colours[_knob(r["setting"])],
            ms=5,
            alpha=0.8,
            elinewidth=0.7,
        )
        label = ",".join(f"{k}={v}" for k, v in r["setting"].items())
        if r["breakup"]["p"] > 0:  # FC alone would hide flocks that fly apart
            label += f" (break-up {100 * r['breakup']['p']:.0f}%)"
            ax.plot(100 * fc["p"], g, "x", color="k", ms=7)
        if label:
            ax.annotate(label, (100 * fc["p"], g), fontsize=6, xytext=(3, 2),
                        textcoords="offset points")  # fmt: skip
    for k, c in colours.items():
        ax.plot([], [], "o", color=c, label=k)
    for J, m in markers.items():
        ax.plot([], [], m, color="0.4", label="J = " + ",".join(f"{v:g}" for v in J))
    ax.plot([], [], "x", color="k", label="some trials broke up")
    ax.axhline(0.6, color="k", ls=":", lw=0.8)
    ax.axhline(1 / 3, color="0.5", ls="--", lw=0.8)
    ax.set_xlabel("FC, % of held-out trials (Wilson 95%)")
    ax.set_ylabel("gamma(1) (+- 1.96 SE)")
    _save(fig, ax, out, title, fontsize=6, loc="best", ncol=2)


def gamma_n(items: list[str], out: Path, title: str) -> None:
    """gamma(n) with 95% bands of `flock-opt evaluate` JSON files ("path:label")."""
    fig, ax = _axes((7.5, 4.8))
    for i, item in enumerate(items):
        path, _, label = item.partition(":")
        d = json.loads(Path(path).read_text(encoding="utf-8"))
        n = np.asarray(d["n"])
        g = np.asarray(d["gamma"], dtype=float)
        lo = np.asarray(d["gamma_ci_low"], dtype=float)
        hi = np.asarray(d["gamma_ci_high"], dtype=float)
        tag = f"{label or path} (FC {100 * d['fc']:.1f}%, {d['trials']} trials)"
        ax.plot(n, g, "-o", ms=3, color=f"C{i}", label=tag)
        ax.fill_between(n, lo, hi, color=f"C{i}", alpha=0.25)
    ax.axhline(1 / 3, color="0.4", ls="--", lw=0.8, label="isotropy 1/3")
    ax.axvspan(7, 14, color="0.9", zorder=-1)
    ax.set_xlabel("neighbour rank n")
    ax.set_ylabel("gamma(n)")
    _save(fig, ax, out, title)


def n_star(gamma: list[float]) -> int:
    """The largest n* with gamma(k) > 1/3 for every k <= n* (0 if gamma(1) <= 1/3)."""
    for k, g in enumerate(gamma):
        if not g > 1 / 3:
            return k
    return len(gamma)


def shape(paths: list[Path], out: Path, title: str) -> None:
    """gamma(1) against n* for the (setting, J) pairs with no collision and no break-up."""
    recs = [r for r in _records(paths) if r["fc"]["count"] == 0 and r["breakup"]["count"] == 0]
    colours = _knob_colours(recs)
    fig, ax = _axes((7.5, 5))
    rng = np.random.default_rng(0)  # horizontal jitter only, to separate equal n*
    for r in recs:
        x = n_star(r["gamma"]) + rng.uniform(-0.15, 0.15)
        ax.errorbar(x, r["gamma"][0], yerr=1.96 * r["gamma_sem"][0], fmt="o", ms=5,
                    color=colours[_knob(r["setting"])], alpha=0.8)  # fmt: skip
        label = ",".join(f"{k}={v}" for k, v in r["setting"].items()) or "base"
        ax.annotate(label, (x, r["gamma"][0]), fontsize=6, xytext=(3, 2),
                    textcoords="offset points")  # fmt: skip
    for k, c in colours.items():
        ax.plot([], [], "o", color=c, label=k)
    ax.axhline(0.6, color="k", ls=":", lw=0.8)
    ax.axvline(6, color="0.5", ls="--", lw=0.8)
    ax.set_xlabel("n*: gamma(n) > 1/3 for every n <= n* (point estimates)")
    ax.set_ylabel("gamma(1) (+- 1.96 SE)")
    _save(fig, ax, out, title)


def _rate(p: float, m: int) -> str:
    """A share of m trials as "x% [low, high]" (Wilson 95%)."""
    r = wilson_rate(np.arange(m) < round(p * m))
    return f"{100 * r['p']:.1f}% [{100 * r['ci_low']:.1f}, {100 * r['ci_high']:.1f}]"


def _at(g: np.ndarray, se: np.ndarray, k: int) -> str:
    """gamma(k) +- SE, or "-" beyond the measured ranks."""
    return f"{g[k - 1]:.3f} +- {se[k - 1]:.3f}" if k <= len(g) else "-"


def summary(items: list[str]) -> None:
    """Print one markdown row per evaluate.json: rates, gamma at n = 1, 6, 10, 25, ranks vs 1/3.

    A rank counts as above (below) 1/3 when gamma(n) lies more than 2 SE above
    (below) it, the rule of docs/REPRODUCTION.md.
    """
    print("| flock | trials | FC | break-up | gamma(1) | gamma(6) | mean gamma(7..14) "
          "| gamma(25) | ranks > 1/3 | ranks < 1/3 |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for item in items:
        path, _, label = item.partition(":")
        d = json.loads(Path(path).read_text(encoding="utf-8"))
        m = int(d["trials"])
        g = np.asarray(d["gamma"], dtype=float)
        se = np.asarray(d["gamma_sem"], dtype=float)
        n = np.asarray(d["n"])
        above = [int(k) for k in n[g - 2 * se > 1 / 3]]
        below = [int(k) for k in n[g + 2 * se < 1 / 3]]
        mid = (n >= 7) & (n <= 14)

        print(
            f"| {label or path} | {m} | {_rate(d['fc'], m)} | {_rate(d['breakup_rate'], m)} "
            f"| {_at(g, se, 1)} | {_at(g, se, 6)} | {g[mid].mean():.3f} | {_at(g, se, 25)} "
            f"| {rank_list(above)} "
            f"| {rank_list(below)} |"
        )


def main(argv: list[str] | None = None) -> int:
    """Draw one figure."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    for name, title in (
        ("tradeoff", "gamma(1) against FC on held-out trials"),
        ("gamma-n", "gamma(n), 95% bands; grey: 7 <= n <= 14"),
        ("shape", "collision-free and break-up-free pairs: gamma(1) against n*"),
    ):
        f = sub.add_parser(name)
        if name == "gamma-n":
            f.add_argument("items", nargs="+", help="evaluate.json[:label]")
        else:
            f.add_argument("jsonl", nargs="+", type=Path)
        f.add_argument("--out", type=Path, required=True)
        f.add_argument("--title", default=title)
    s = sub.add_parser("summary")
    s.add_argument("items", nargs="+", help="evaluate.json[:label]")
    args = ap.parse_args(argv)
    if args.what == "shape":
        shape(args.jsonl, args.out, args.title)
    elif args.what == "summary":
        summary(args.items)
    elif args.what == "tradeoff":
        tradeoff(args.jsonl, args.out, args.title)
    else:
        gamma_n(args.items, args.out, args.title)
    return 0


if __name__ == "__main__":
    sys.exit(main())
