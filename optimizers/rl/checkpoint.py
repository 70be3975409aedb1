"""Checkpoints of an SB3 training run in its run directory (what --resume continues).

Files: DIR/rl_checkpoint.zip (the model), DIR/rl_replay_buffer.pkl (SAC's
replay buffer), DIR/rl_state.json {"timesteps", "train_rows", "done"}.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["restore", "save_checkpoint", "write_state"]

CHECKPOINT = "rl_checkpoint.zip"
REPLAY_BUFFER = "rl_replay_buffer.pkl"
STATE = "rl_state.json"


def write_state(rundir: Any, timesteps: int, train_rows: int, done: bool) -> None:
    """DIR/rl_state.json: training steps and history rows so far, finished or not."""
    rundir.write_json(STATE, {"timesteps": timesteps, "train_rows": train_rows, "done": done})


def save_checkpoint(model: Any, rundir: Any, timesteps: int, train_rows: int) -> None:
    """Save the model (and SAC's replay buffer) and the step count, the model atomically."""
    ckpt = rundir.path / CHECKPOINT
    tmp = ckpt.with_name("rl_checkpoint.tmp.zip")
    model.save(str(tmp))
    tmp.replace(ckpt)
    if hasattr(model, "save_replay_buffer"):
        model.save_replay_buffer(str(rundir.path / REPLAY_BUFFER))
    write_state(rundir, timesteps, train_rows, done=False)


def restore(rundir: Any, load: Callable[[str], Any]) -> tuple[Any, int, int]:
    """The last checkpoint of `rundir`: (model, timesteps, train_rows), or (None, 0, 0).

    Args:
        rundir: The run directory, or None.
        load: callable(path of the model zip) -> the SB3 model.
    """
    if rundir is None or not (rundir.path / STATE).is_file():
        return None, 0, 0
    ckpt = rundir.path / CHECKPOINT
    if not ckpt.is_file():
        return None, 0, 0
    state = rundir.read_json(STATE)
    model = load(str(ckpt))
    buf = rundir.path / REPLAY_BUFFER
    if buf.is_file() and hasattr(model, "load_replay_buffer"):
        model.load_replay_buffer(str(buf))
    return model, int(state["timesteps"]), int(state["train_rows"])
