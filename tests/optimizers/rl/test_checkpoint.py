"""Checkpoints of a training run: nothing to restore, then a saved one restored."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from optimizers.rl import checkpoint


class Dir:
    """The part of RunDir the checkpoints use."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def write_json(self, name: str, data: Any) -> None:
        (self.path / name).write_text(json.dumps(data))

    def read_json(self, name: str) -> Any:
        return json.loads((self.path / name).read_text())


class Model:
    def __init__(self, tag: str = "") -> None:
        self.tag = tag

    def save(self, path: str) -> None:
        Path(path).write_text(self.tag)


def test_restore_without_a_checkpoint(tmp_path: Path) -> None:
    assert checkpoint.restore(None, Model) == (None, 0, 0)
    assert checkpoint.restore(Dir(tmp_path), Model) == (None, 0, 0)
    checkpoint.write_state(Dir(tmp_path), 10, 2, done=True)  # a state without a model
    assert checkpoint.restore(Dir(tmp_path), Model) == (None, 0, 0)


def test_save_then_restore(tmp_path: Path) -> None:
    rundir = Dir(tmp_path)
    checkpoint.save_checkpoint(Model("trained"), rundir, timesteps=40, train_rows=7)
    assert rundir.read_json("rl_state.json") == {"timesteps": 40, "train_rows": 7, "done": False}
    model, steps, rows = checkpoint.restore(rundir, lambda p: Model(Path(p).read_text()))
    assert (model.tag, steps, rows) == ("trained", 40, 7)
    assert not (tmp_path / "rl_checkpoint.tmp.zip").exists()  # replaced atomically
