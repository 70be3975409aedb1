"""Outputs-unchanged check: run every user-facing experiment tiny, hash what it writes.

    python tools/check_outputs.py --out DIR --write MANIFEST.json   # record
    python tools/check_outputs.py --out DIR --against MANIFEST.json # compare (exit 1 on a diff)

What runs (through the installed `flock-opt` console script, one process per
command, so that each starts from a clean interpreter as a user's would):

- `flock-opt optimize` for every registry entry (ga, cmaes, sa, random, ppo,
  sac, ppo-shared when the CLI accepts it) on Flock-Metric-v0, and the GA and
  CMA-ES on Flock-Topological-v0, at 30 agents, 2 gamma samples per
  observation, 2 trials, budget 12 episodes, 4 held-out trials, seed 3;
- `flock-opt optimize --resume` of a finished run (must print, not re-run);
- `flock-opt compare` of ga, cmaes, random x seeds 0, 1 at the same sizes;
- `flock-opt reproduce all` with `SMOKE_ARGS` of optimizers/experiments/reproduce/targets.py
  (3 trials, 30 agents, 2 samples, 1 GA generation, 1 GA run, 2 GA trials, 2
  survey weights; the tests' settings), which runs every target and part once.

What is hashed: every *.json, *.csv and *.md file written, after
canonicalisation that removes what legitimately changes from run to run:

- JSON keys `wall_seconds`, `wall_median_s`, `wall_total_s` and any key that
  ends in `_seconds` (timings); `command` (holds the absolute --out path);
  reproduce's `meta` block (command, wall time, git commit, versions);
- CSV columns whose header contains "wall" (history.csv `wall_seconds`,
  summary.csv / per_run.csv wall columns);
- Markdown table columns whose header contains "wall", and prose lines with
  " s;" / " s)" timings are not present in summary.md (checked: none);
- the --out path, replaced by "<OUT>" in any remaining string.

tools/outputs-3b5a5c8.json is the manifest of commit 3b5a5c8 (before the
run library and the new layout), tools/outputs-330dcf3.json that of 330dcf3
(after the second layout session and the speed work's SIMD metric update,
which changes metric numbers by <= 4e-15) and tools/outputs-4a5a28d.json that of
4a5a28d (before the second layout session; 4a5a28d itself differs from
3b5a5c8's manifest in 38 files and has 12 new ones, what landed between
them), both recorded on the
2-core development machine with numba's default threads; compare against one
with --against (hashes of chaotic trajectories may differ on another CPU or
numba version: then record the old commit's manifest on that machine with
--source).

PNG figures and RL model.zip files are not hashed (matplotlib and zip embed
versions/timestamps); they are listed with their presence only.

Numba: `--threads N` sets NUMBA_NUM_THREADS for every command, so running
twice with 1 and 2 threads and comparing the manifests checks that the thread
count does not change a result; `--no-jit` sets NUMBA_DISABLE_JIT=1 and runs
only the small set (ga and cmaes on 10 agents, 1 sample; pure-Python kernels
are ~1000x slower), to be compared with `--small` (the same set compiled).
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from optimizers.experiments.reproduce.targets import SMOKE_ARGS

TINY_ENV = ["--env-kwarg", "n_agents=30", "--env-kwarg", "n_samples=2"]
TINY_RUN = ["--trials", "2", "--heldout-trials", "4", "--budget-episodes", "12", "--quiet"]
OPTIMIZERS = ("ga", "cmaes", "sa", "random", "ppo", "sac", "ppo-shared")
REPRODUCE_TINY = list(SMOKE_ARGS)  # the same flags as the tests' `reproduce all`
DROP_KEYS = {"wall_seconds", "wall_median_s", "wall_total_s", "command", "meta"}


def commands(small: bool) -> list[tuple[str, list[str]]]:
    """(name, argv after `flock-opt`) of every command, in order (`small`: the no-JIT set)."""
    env = ["--env-kwarg", "n_agents=10", "--env-kwarg", "n_samples=1"] if small else TINY_ENV
    out: list[tuple[str, list[str]]] = []
    names = OPTIMIZERS[:2] if small else OPTIMIZERS
    for name in names:
        d = f"optimize/metric-{name}"
        argv = ["optimize", "--optimizer", name, "--seed", "3", *TINY_RUN, *env]
        if name == "ppo-shared":  # a per-agent policy: needs the per-agent env
            argv += ["--env", "Flock-Metric-PerAgent-v0"]
        out.append((d, argv))
    if small:
        return out
    for name in ("ga", "cmaes"):
        d = f"optimize/topological-{name}"
        argv = ["optimize", "--optimizer", name, "--env", "Flock-Topological-v0", "--seed", "3"]
        out.append((d, [*argv, *TINY_RUN, *TINY_ENV]))
    out.append(("compare", ["compare", "--optimizers", "ga,cmaes,random", "--seeds", "2",
                            "--budget-episodes", "12", "--trials", "2", "--heldout-trials", "4",
                            "--quiet", *TINY_ENV]))  # fmt: skip
    out.append(("reproduce", ["reproduce", "all", *REPRODUCE_TINY]))
    return out


def canonical(path: Path, root: Path) -> bytes:
    """The bytes of `path` without timings and paths (see the module docstring)."""
    text = path.read_text(encoding="utf-8").replace(str(root), "<OUT>")
    if path.suffix == ".json":
        return json.dumps(_drop(json.loads(text)), sort_keys=True, indent=1).encode()
    if path.suffix == ".csv":
        rows = list(csv.reader(io.StringIO(text)))
        if not rows:
            return b""
        keep = [i for i, h in enumerate(rows[0]) if "wall" not in h]
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows([[r[i] for i in keep] for r in rows])
        return buf.getvalue().encode()
    return _markdown(text).encode()


def _drop(value: Any) -> Any:
    if isinstance(value, dict):
        return {
            k: _drop(v)
            for k, v in value.items()
            if k not in DROP_KEYS and not k.endswith("_seconds")
        }
    if isinstance(value, list):
        return [_drop(v) for v in value]
    return value


def _markdown(text: str) -> str:
    """Drop the table columns whose header names wall time."""
    out, drop = [], set[int]()
    for line in text.splitlines():
        if not line.startswith("|"):
            drop = set()
            out.append(line)
            continue
        cells = line.strip().strip("|").split("|")
        if not drop and not set(line) <= set("|-: "):
            drop = {i for i, c in enumerate(cells) if "wall" in c}
        out.append("|".join(c for i, c in enumerate(cells) if i not in drop))
    return "\n".join(out) + "\n"


def manifest(root: Path) -> dict[str, str]:
    """Relative path -> sha256 of its canonical bytes ("present" for unhashed files)."""
    files: dict[str, str] = {}
    for p in sorted(root.rglob("*")):
        if not p.is_file() or p.name == ".lock":
            continue
        rel = str(p.relative_to(root))
        if p.suffix in (".json", ".csv", ".md"):
            files[rel] = hashlib.sha256(canonical(p, root)).hexdigest()
        else:
            files[rel] = "present"
    return files


#: Runs `flock-opt` from the source tree in argv[1] (before the editable install's finder).
BOOT = (
    "import sys; src = sys.argv.pop(1); sys.path.insert(0, src); "
    "sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in type(f).__module__ "
    "and 'editable' not in getattr(f, '__name__', '')]; "
    "from optimizers.cli import main; sys.exit(main())"
)


def run_all(
    root: Path, threads: int | None, no_jit: bool, source: Path | None, small: bool = False
) -> dict[str, Any]:
    """Run every command into `root`; returns {name: {"code", "seconds"}}.

    With `source`, the package is imported from that source tree (e.g. a `git
    worktree` of another commit) with this interpreter's dependencies.
    """
    if source is None:
        exe = [str(Path(sys.executable).with_name("flock-opt"))]
    else:
        exe = [sys.executable, "-c", BOOT, str(source.absolute())]
    env = dict(os.environ)
    if threads is not None:
        env["NUMBA_NUM_THREADS"] = str(threads)
    if no_jit:
        env["NUMBA_DISABLE_JIT"] = "1"
    log: dict[str, Any] = {}
    for name, argv in commands(small):
        target = root / name
        argv = [*argv, "--out", str(target)]
        t0 = time.perf_counter()
        proc = subprocess.run([*exe, *argv], env=env, capture_output=True, text=True)
        log[name] = {"code": proc.returncode, "seconds": round(time.perf_counter() - t0, 1)}
        if proc.returncode != 0:
            log[name]["stderr"] = proc.stderr.strip().splitlines()[-3:]
        print(f"{name}: exit {proc.returncode} in {log[name]['seconds']} s", file=sys.stderr)
        if name.startswith("optimize/metric-ga") and proc.returncode == 0:
            again = subprocess.run(
                [*exe, *argv, "--resume"], env=env, capture_output=True, text=True
            )
            log[name]["resume_code"] = again.returncode
    return log


#: The top-level entries of --out that this tool writes (all it may empty).
OWN = frozenset({"compare", "optimize", "reproduce"})


def main(argv: list[str] | None = None) -> int:
    """Run, hash, and write or compare the manifest; returns the exit code."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--out", required=True, help="work directory (emptied first; new, empty or its own)"
    )
    p.add_argument("--write", help="write the manifest here")
    p.add_argument("--against", help="compare with this manifest; exit 1 on a difference")
    p.add_argument("--threads", type=int, default=None, help="NUMBA_NUM_THREADS")
    p.add_argument("--no-jit", action="store_true", help="NUMBA_DISABLE_JIT=1, the small set")
    p.add_argument("--small", action="store_true", help="only the small set (ga, cmaes)")
    p.add_argument("--source", type=Path, help="import the package from this source tree")
    args = p.parse_args(argv)
    root = Path(args.out).absolute()
    foreign = sorted(c.name for c in root.iterdir() if c.name not in OWN) if root.is_dir() else []
    if foreign or (root.exists() and not root.is_dir()):
        # --out is emptied first: refuse a directory this tool did not fill.
        p.error(f"--out {root} holds other files ({', '.join(foreign[:5]) or root.name}); "
                "it is emptied first, so name a new or empty directory")  # fmt: skip
    shutil.rmtree(root, ignore_errors=True)
    root.mkdir(parents=True)
    log = run_all(root, args.threads, args.no_jit, args.source, args.small or args.no_jit)
    files = manifest(root)
    record = {
        "source": str(args.source or ""),
        "threads": args.threads,
        "no_jit": args.no_jit,
        "runs": log,
        "files": files,
    }
    if args.write:
        Path(args.write).write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    if not args.against:
        return 0
    old = json.loads(Path(args.against).read_text())
    return report(old, record)


def report(old: dict[str, Any], new: dict[str, Any]) -> int:
    """Print the differences of two manifests; 0 if the files are identical."""
    a, b = old["files"], new["files"]
    diff = sorted(k for k in a.keys() & b.keys() if a[k] != b[k])
    gone, added = sorted(a.keys() - b.keys()), sorted(b.keys() - a.keys())
    codes = {k: (old["runs"].get(k, {}).get("code"), v["code"]) for k, v in new["runs"].items()}
    changed_codes = {k: v for k, v in codes.items() if v[0] != v[1]}
    for title, items in (("differ", diff), ("missing", gone), ("new", added)):
        for k in items:
            print(f"{title}: {k}")
    for k, (c0, c1) in changed_codes.items():
        print(f"exit code of {k}: {c0} -> {c1}")
    same = not diff and not gone and not added and not changed_codes
    print(f"{len(a.keys() & b.keys()) - len(diff)} files identical; "
          f"{len(diff)} differ, {len(gone)} missing, {len(added)} new")  # fmt: skip
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
