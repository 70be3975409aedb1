"""The episode viewer: one self-contained HTML page of a recording (`flock-opt view FILE.npz`).

The page is built on plotly.js (a 3D scatter of the agents with their headings
and a 2D timeline of gamma_t(n)): the vendored gl3d partial bundle of plotly.js
(flock_env/_vendor/, 1.75 MB; or, where an installation lacks it, the full
bundle of the `plotly` package) is inlined gzip-compressed and base64-encoded
(about 0.7 MB) and unpacked by the browser's DecompressionStream, so the page
needs no network and opens from file://. The recorded data are inlined the
same way, as float32 arrays.

What the page shows (see `flock_env/_viewer_page.py` for the script):
    * the agents of one flock in 3D, relative to its centre of mass (the camera
      follows the centre of mass; the box is +-R_break, as in the rgb_array
      view), each with a line of R0 / 2 along its heading, coloured by speed (m/s),
      the distance to its n-th nearest neighbour (m) or its weights J_k;
    * the flock's frame: the mean heading Vhat (red arrow) and the axis W of
      gamma_t(n) (green, the eigenvector of M's smallest eigenvalue,
      `measures.anisotropy_axis`, oriented along Vhat);
    * a time slider and play/pause (real time), with the time in seconds;
    * gamma_t(1) and gamma_t(n) (n chosen in the page) over time with a cursor;
    * the collision and breaking-up frames marked on the timeline, the agents
      involved in an event drawn in red at the first recorded frame at or after it;
    * a header with the env id, J, the seed and the headline numbers.

Subsampling rule for large flocks: at most `max_agents` (default 1000) agents
are drawn: every k-th agent by index, k = ceil(N / max_agents), plus every agent
involved in an event, if that adds no more than max_agents agents (else only
the first max_agents of them by index). Everything measured (gamma, the
neighbour distances, W, the centre of mass) uses all N agents.
"""

from __future__ import annotations

import base64
import functools
import gzip
import html
import json
import math
import os
import re
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from flock_env import measures
from flock_env._viewer_page import PAGE_TEMPLATE
from flock_env.record import Recording, load

FloatArray = npt.NDArray[np.float64]

__all__ = ["MAX_AGENTS", "page_html", "write_page"]

MAX_AGENTS = 1000
"""Default largest number of agents drawn per flock (see the module docstring)."""


#: The vendored plotly.js partial bundle (see flock_env/_vendor/README.md).
VENDORED_PLOTLY = "_vendor/plotly-gl3d.min.js"


def _plotly_js() -> bytes:
    """plotly.js: the vendored gl3d bundle, else the `plotly` package's full bundle."""
    vendored = resources.files("flock_env").joinpath(VENDORED_PLOTLY)
    if vendored.is_file():
        return vendored.read_bytes()
    try:  # an installation without the package data: the plotly package's bundle
        from plotly.offline import get_plotlyjs
    except ImportError as err:
        raise ImportError(
            f"the viewer needs plotly.js: flock_env/{VENDORED_PLOTLY} is missing from this "
            "installation (reinstall flock-opt from its source tree) and the plotly package "
            "is not installed (pip install plotly)"
        ) from err
    return get_plotlyjs().encode("utf-8")


@functools.lru_cache(maxsize=1)
def _plotly_js_packed() -> tuple[str, str]:
    """(base64 of gzip of plotly.js, its version from the file's banner)."""
    js = _plotly_js()
    found = re.search(rb"plotly\.js[^\n]*? v(\d+\.\d+\.\d+)", js[:400])
    version = found.group(1).decode() if found else "unknown version"
    packed = base64.b64encode(gzip.compress(js, compresslevel=9, mtime=0)).decode("ascii")
    return packed, version


def _drawn_agents(rec: Recording, max_agents: int) -> npt.NDArray[np.int64]:
    """Indices of the agents drawn (the subsampling rule of the module docstring)."""
    n = rec.n_agents
    k = max(1, math.ceil(n / max_agents))
    base = np.arange(0, n, k, dtype=np.int64)
    involved = np.unique(np.array([a for e in rec.events for a in e.agents], dtype=np.int64))
    extra = np.setdiff1d(involved, base)[:max_agents]
    return np.union1d(base, extra).astype(np.int64)


def _flock_arrays(
    rec: Recording, b: int, drawn: npt.NDArray[np.int64], rank: int
) -> dict[str, FloatArray]:
    """Per-frame arrays of flock b for the page, all float32-ready."""
    X, V = rec.X[:, b], rec.V[:, b]  # (F, N, 3)
    com = X.mean(axis=1)  # (F, 3)
    Y = X[:, drawn] - com[:, None, :]
    heading = measures.unit(V[:, drawn])
    speed = np.linalg.norm(V[:, drawn], axis=-1) * rec.params.frame_rate  # m/s
    dist, _ = measures.nearest_neighbours(X, rank)  # all agents: the true neighbours
    dn = dist[:, drawn, rank - 1]
    vhat = measures.unit(V.mean(axis=1))  # (F, 3)
    W = measures.anisotropy_axis(X, rank)  # (F, 3), NaN where M is irregular
    sign = np.where(np.sum(W * vhat, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    W = np.nan_to_num(W * sign)  # drawn along Vhat; an irregular M draws no axis
    J = rec.J[:, b]  # (T, K) or (T, N, K)
    if rec.per_agent:
        J = J[:, drawn]
    else:  # one row for all agents: (T, 1, K)
        J = J[:, None, :]
    if J.shape[0] == 0:  # no interval flown yet: no weights to colour by
        J = np.full((1, 1, rec.params.n_weights), np.nan)
    return {
        "Y": Y,
        "H": heading,
        "speed": speed,
        "dn": dn,
        "com": com,
        "vhat": vhat,
        "W": W,
        "J": J,
    }


def _half_width(rec: Recording, b: int) -> float:
    """Half the side in m of flock b's view box: 1.15 x its largest radius, at most 1.1 R_break."""
    X = rec.X[:, b]
    r = float(measures.flock_radius(X).max())
    return round(max(min(1.15 * r, 1.1 * rec.params.break_radius), 4.0 * rec.params.body_length), 4)


def _nan_to_none(a: npt.ArrayLike) -> list[Any]:
    return [None if not math.isfinite(v) else round(float(v), 6) for v in np.ravel(a)]


def _range(a: FloatArray) -> list[float]:
    """A robust colour range: the 5th to 95th percentile (a flat range is widened)."""
    lo, hi = (float(v) for v in np.percentile(a, [5.0, 95.0]))
    if not hi > lo:
        lo, hi = lo - 0.5, hi + 0.5
    return [lo, hi]


def _headline(rec: Recording, b: int) -> dict[str, Any]:
    """The trial's headline numbers for the header."""
    g = rec.gamma[:, b]  # (T, n_max)
    valid = np.isfinite(g)
    n_valid = valid.sum(axis=0)
    total = np.where(valid, g, 0.0).sum(axis=0)
    mean = np.divide(total, n_valid, out=np.full(total.shape, np.nan), where=n_valid > 0)
    coll = [e for e in rec.events if e.flock == b and e.kind == 0]
    brk = [e for e in rec.events if e.flock == b and e.kind == 1]
    fr = rec.params.frame_rate
    return {
        "gamma": _nan_to_none(mean),
        "dropped": [int(v) for v in (g.shape[0] - n_valid)],
        "collisions": len(coll),
        "first_collision_s": None if not coll else coll[0].frame / fr,
        "breakups": len(brk),
        "first_breakup_s": None if not brk else brk[0].frame / fr,
    }


def _pack(arrays: list[FloatArray]) -> tuple[str, list[list[int]]]:
    """Concatenate float32 arrays, gzip, base64; returns (text, [[offset, length], ...])."""
    parts, index, offset = [], [], 0
    for a in arrays:
        f = np.ascontiguousarray(a, dtype="<f4").ravel()
        parts.append(f.tobytes())
        index.append([offset, int(f.size)])
        offset += int(f.size)
    blob = gzip.compress(b"".join(parts), compresslevel=6, mtime=0)
    return base64.b64encode(blob).decode("ascii"), index


def page_html(
    rec: Recording,
    *,
    rank: int = 1,
    max_agents: int = MAX_AGENTS,
    title: str | None = None,
) -> str:
    """The viewer page of a recording, as one HTML string.

    Args:
        rec: The recording.
        rank: The neighbour rank n of the colour "distance to the n-th neighbour"
            and of the drawn axis W (gamma_t(n) of any n <= n_max is chosen in the page).
        max_agents: Draw at most this many agents per flock (subsampling rule in
            the module docstring).
        title: Page title (default: the env id or the model).

    Returns:
        The page's text.
    """
    n_max = int(rec.gamma.shape[2])
    if isinstance(rank, bool) or not isinstance(rank, int | np.integer) or not 1 <= rank:
        raise ValueError(f"rank must be an integer >= 1, got {rank!r}")
    if rank > rec.n_agents - 1:
        raise ValueError(f"rank must be <= N - 1 = {rec.n_agents - 1}, got {rank}")
    if isinstance(max_agents, bool) or not isinstance(max_agents, int) or max_agents < 1:
        raise ValueError(f"max_agents must be an integer >= 1, got {max_agents!r}")
    drawn = _drawn_agents(rec, max_agents)
    p = rec.params
    flocks, arrays = [], []
    names = ["Y", "H", "speed", "dn", "com", "vhat", "W", "J"]
    for b in range(rec.n_flocks):
        fa = _flock_arrays(rec, b, drawn, rank)
        base = len(arrays)
        arrays.extend(fa[k] for k in names)
        flocks.append(
            {
                # A string: seeds go up to 2^64, beyond JavaScript's exact integers.
                "seed": None if rec.seeds[b] is None else str(rec.seeds[b]),
                "arrays": {k: base + i for i, k in enumerate(names)},
                "gamma": [_nan_to_none(rec.gamma[:, b, k]) for k in range(n_max)],
                "range": {"speed": _range(fa["speed"]), "dn": _range(fa["dn"])},
                "headline": _headline(rec, b),
                "half_width": _half_width(rec, b),
                "J0": [round(float(v), 6) for v in np.ravel(rec.J[0, b])][: p.n_weights]
                if rec.J.shape[0] > 0 and not rec.per_agent
                else None,
            }
        )
    blob, index = _pack(arrays)
    plotly_js, plotly_version = _plotly_js_packed()
    model = rec.model
    K = p.n_weights
    meta = {
        "env_id": rec.env_id,
        "model": model,
        "n_agents": rec.n_agents,
        "n_flocks": rec.n_flocks,
        "drawn": drawn.tolist(),
        "subsample": int(max(1, math.ceil(rec.n_agents / max_agents))),
        "frames": rec.frame.tolist(),
        "frame_rate": p.frame_rate,
        "sample_every": p.sample_every,
        "sample_frames": rec.sample_frames.tolist(),
        "n_max": n_max,
        "rank": int(rank),
        "K": K,
        "weight_names": (
            ["cohesion", "alignment", "separation"]
            if model == "metric"
            else ["cohesion", "alignment", "separation", "global cohesion"]
        ),
        "per_agent": rec.per_agent,
        "steps": int(rec.J.shape[0]),
        "break_radius": p.break_radius,
        "body_length": p.body_length,
        "R0": p.R0,
        "border": rec.border,
        "events": [
            {"kind": e.kind, "flock": e.flock, "frame": e.frame, "agents": list(e.agents)}
            for e in rec.events
        ],
        "flocks": flocks,
        "index": index,
        "info": rec.info,
        "plotly_version": plotly_version,
    }
    heading = title or (rec.env_id or f"{model} flock")
    return (
        PAGE_TEMPLATE.replace("__TITLE__", html.escape(heading))
        .replace("__META__", json.dumps(meta, separators=(",", ":")).replace("</", "<\\/"))
        .replace("__DATA__", blob)
        .replace("__PLOTLY__", plotly_js)
    )


def write_page(
    recording: Recording | str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    **kwargs: Any,
) -> Path:
    """Write the viewer page of a recording (or of a .npz file) and return its path.

    Args:
        recording: A Recording or the path of a .npz recording.
        out: The page's path; default the .npz path with .html (required for a
            Recording object).
        **kwargs: Passed to `page_html` (rank, max_agents, title).

    Returns:
        The path of the page.
    """
    if isinstance(recording, Recording):
        if out is None:
            raise ValueError("out is required when a Recording object is given")
        rec = recording
    else:
        rec = load(recording)
        if out is None:
            out = Path(recording).with_suffix(".html")
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page_html(rec, **kwargs), encoding="utf-8")
    return path
