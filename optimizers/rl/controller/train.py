"""Training a closed-loop controller with held-out evaluations every N steps, resumable.

    run = train_controller(ControllerConfig(algo="ppo", total_steps=300_000,
                                            eval_every=25_600, out=Path("runs/x")))

The loop: SB3's `learn` in chunks of `eval_every` env steps (whole PPO
rollouts); after each chunk the deterministic policy (observations
normalised with the frozen VecNormalize statistics, as the zoo evaluates)
flies the held-out trials (`heldout.fly`), a row is appended to
OUT/curve.csv, and a checkpoint is written: OUT/checkpoint.zip (the model
with its optimiser state), OUT/vecnormalize.pkl, OUT/replay_buffer.pkl
(SAC) and OUT/state.json (steps done, wall time so far), each replaced
atomically, state.json last. `resume=True` (the default) loads them and
continues; a finished run is not retrained. The training envs of a resumed
run start new episodes from seed + steps done, so a resumed run continues
the same model and statistics but is not bit-identical to an uninterrupted
one.

The curve row at steps = 0 is the untrained policy, i.e. J* (or the box's
centre with start="centre"; see algos).
Rates: "train_steps_per_s" is env steps over the wall time of `learn`
alone (simulation + SB3 + torch), "steps_per_s" over the chunk's wall time
including the held-out evaluation.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.rl.controller import algos
from optimizers.rl.controller.config import STARTS, ControllerConfig
from optimizers.rl.controller.heldout import Flight, fly, heldout_trial_seeds

__all__ = ["CURVE_FIELDS", "STARTS", "ControllerConfig", "ControllerRun", "policy_controller",
           "train_controller"]  # fmt: skip

CURVE_FIELDS = ("steps", "wall_s", "train_steps_per_s", "steps_per_s", "gamma", "gamma_sem",
                "fc", "breakup", "train_episodes", "train_gamma", "train_terminated",
                "j1", "j2", "j3")  # fmt: skip


@dataclass(frozen=True)
class ControllerRun:
    """What `train_controller` returns.

    Attributes:
        config: The run's configuration.
        steps: Env steps trained.
        wall_s: Wall time of the whole run (all its sessions), s.
        curve: The rows of curve.csv (dicts of CURVE_FIELDS).
        model: The trained SB3 model.
        vecnormalize: Its VecNormalize (frozen: training = False).
    """

    config: ControllerConfig
    steps: int
    wall_s: float
    curve: list[dict[str, float]]
    model: Any
    vecnormalize: Any


def policy_controller(model: Any, vecnormalize: Any) -> Any:
    """callable(raw obs (M, ...)) -> deterministic weights (M, ...): the trained controller."""

    def act(obs: npt.NDArray[np.float32]) -> npt.NDArray[np.float64]:
        action, _ = model.predict(vecnormalize.normalize_obs(obs), deterministic=True)
        return np.asarray(action, dtype=np.float64)

    return act


def _atomic_save(save: Any, path: Path) -> None:
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    save(str(tmp))
    tmp.replace(path)


def _read_curve(path: Path) -> list[dict[str, float]]:
    if not path.is_file():
        return []
    with open(path, encoding="utf-8") as fh:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def _write_curve(path: Path, rows: list[dict[str, float]]) -> None:
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CURVE_FIELDS)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def _build_env(cfg: ControllerConfig, seed: int) -> Any:
    from stable_baselines3.common.vec_env import VecNormalize

    from optimizers.rl.controller.vecenv import AgentPooledVecNormalize, FlockSB3VecEnv

    venv = FlockSB3VecEnv(cfg.env_id, cfg.n_envs, seed, dict(cfg.env_kwargs))
    gamma = float(algos.hyperparameters(cfg.algo, cfg.n_envs)["gamma"])
    cls = AgentPooledVecNormalize if cfg.algo == "ppo-agent" else VecNormalize
    # The zoo's `normalize: true`: observations and rewards, clip 10, the learner's gamma.
    return venv, cls(venv, norm_obs=True, norm_reward=True, gamma=gamma)


def evaluate(cfg: ControllerConfig, model: Any, vecnormalize: Any, seeds: list[int],
             record: bool = False) -> Flight:  # fmt: skip
    """The deterministic policy on the held-out trials (frozen normalisation)."""
    training = vecnormalize.training
    vecnormalize.training = False
    try:
        return fly(cfg.env_id, seeds, policy_controller(model, vecnormalize),
                   dict(cfg.env_kwargs), record=record)  # fmt: skip
    finally:
        vecnormalize.training = training


def _row(steps: int, wall: float, train_rate: float, rate: float, fl: Flight,
         episodes: list[tuple[float, int, float, bool, bool]]) -> dict[str, float]:  # fmt: skip
    s = fl.summary()
    assert fl.actions is not None
    return {
        "steps": float(steps), "wall_s": wall, "train_steps_per_s": train_rate,
        "steps_per_s": rate, "gamma": s["gamma"], "gamma_sem": s["gamma_sem"], "fc": s["fc"],
        "breakup": s["breakup"], "train_episodes": float(len(episodes)),
        "train_gamma": float(np.mean([e[2] for e in episodes])) if episodes else float("nan"),
        "train_terminated": float(np.mean([e[3] or e[4] for e in episodes]))
        if episodes else float("nan"),
    } | {f"j{k + 1}": float(v) for k, v in enumerate(  # the mean weights, steps x trials (x agents)
        fl.actions.reshape(-1, fl.actions.shape[-1]).mean(axis=0, dtype=np.float64))}  # fmt: skip


def _checkpoint(
    out: Path,
    cfg: ControllerConfig,
    model: Any,
    vn: Any,
    curve: list[dict[str, float]],
    state: dict[str, Any],
) -> None:
    # Model, normalisation statistics, replay buffer and curve first; state.json
    # last, so a run interrupted in between resumes from the previous checkpoint.
    _atomic_save(model.save, out / "checkpoint.zip")
    _atomic_save(vn.save, out / "vecnormalize.pkl")
    if cfg.algo == "sac":
        _atomic_save(model.save_replay_buffer, out / "replay_buffer.pkl")
    _write_curve(out / "curve.csv", curve)
    tmp = (out / "state.json").with_suffix(".tmp")
    tmp.write_text(json.dumps(state, indent=1))
    tmp.replace(out / "state.json")


def train_controller(
    cfg: ControllerConfig, *, resume: bool = True, progress: Any = None
) -> ControllerRun:
    """Train (or resume, or load a finished) controller run; see the module docstring.

    Args:
        cfg: The run.
        resume: Continue from OUT's checkpoint if there is one (else start afresh,
            overwriting it).
        progress: A text stream for the progress bar (None: none).

    Returns:
        The ControllerRun.
    """
    import torch as th
    from stable_baselines3.common.vec_env import VecNormalize

    from optimizers.rl.controller.progress import ProgressBar

    th.set_num_threads(cfg.torch_threads)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    R = cfg.rollout_steps()
    total = max(R, -(-cfg.total_steps // R) * R)
    chunk = max(R, -(-cfg.eval_every // R) * R)
    seeds = heldout_trial_seeds(cfg.heldout_trials)
    state_path, ckpt, vn_path = out / "state.json", out / "checkpoint.zip", out / "vecnormalize.pkl"
    buf_path, curve_path = out / "replay_buffer.pkl", out / "curve.csv"
    state: dict[str, Any] = {}
    if resume and state_path.is_file() and ckpt.is_file() and vn_path.is_file():
        state = json.loads(state_path.read_text())
        # Runs saved before `start` existed started at J*.
        saved = {"start": "jstar", **state.get("config", {})}
        if saved != {**cfg.to_json(), "total_steps": saved["total_steps"]}:
            raise ValueError(f"{out} holds a run of another configuration: {state['config']}")
    done = int(state.get("steps", 0))
    wall0 = float(state.get("wall_s", 0.0))
    cls = algos.model_class(cfg.algo)
    venv, vn = _build_env(cfg, cfg.seed + done)
    if state:
        vn = type(vn).load(str(vn_path), venv)
        model = cls.load(str(ckpt), env=vn, device="cpu")
        if cfg.algo == "sac" and buf_path.is_file():
            model.load_replay_buffer(str(buf_path))
        curve = [r for r in _read_curve(curve_path) if r["steps"] <= done]
    else:
        model = algos.make_model(cfg.algo, vn, cfg.seed, cfg.j_start, total)
        curve = []
    t_start = time.perf_counter()
    bar = ProgressBar(total, done, progress)
    if not curve:
        t0 = time.perf_counter()
        fl = evaluate(cfg, model, vn, seeds, record=True)
        curve.append(_row(0, wall0 + time.perf_counter() - t0, float("nan"), float("nan"), fl, []))
        _write_curve(curve_path, curve)
    first = not state
    while done < total:
        steps = min(chunk, total - done)
        t0 = time.perf_counter()
        model.learn(total_timesteps=steps, reset_num_timesteps=first, callback=bar)
        first = False
        t1 = time.perf_counter()
        done = int(model.num_timesteps)
        fl = evaluate(cfg, model, vn, seeds, record=True)
        t2 = time.perf_counter()
        wall = wall0 + (t2 - t_start)
        curve.append(
            _row(done, wall, steps / (t1 - t0), steps / (t2 - t0), fl, venv.pop_episodes())
        )
        bar.note = f"held-out gamma(1) {curve[-1]['gamma']:.4f} (J* row: {curve[0]['gamma']:.4f})"
        state = {"steps": done, "wall_s": wall, "total_steps": total, "config": cfg.to_json()}
        _checkpoint(out, cfg, model, vn, curve, state)
    bar.finish(done)
    model.save(str(out / "model.zip"))
    vn.training = False
    assert isinstance(vn, VecNormalize)
    venv.close()
    return ControllerRun(config=cfg, steps=done, wall_s=float(state.get("wall_s", wall0)),
                         curve=curve, model=model, vecnormalize=vn)  # fmt: skip
