"""A one-line progress bar of a training run (env steps, steps/s, ETA, last held-out gamma)."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from optimizers.rl.sb3 import _require_sb3

_require_sb3()

from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

__all__ = ["ProgressBar"]


class ProgressBar(BaseCallback):
    """Redraw "[#####.....] steps/total  rate steps/s  eta  note" after every rollout.

    Args:
        total: The run's total env steps.
        start: Env steps already done (a resumed run).
        stream: Where to draw (stderr); None draws nothing.
        width: Characters of the bar.
    """

    def __init__(self, total: int, start: int = 0, stream: TextIO | None = sys.stderr,
                 width: int = 30) -> None:  # fmt: skip
        super().__init__(verbose=0)
        self.total, self.start, self.stream, self.width = int(total), int(start), stream, width
        self.note = ""
        self._t0 = time.perf_counter()
        self._last = 0.0

    def line(self, steps: int) -> str:
        """The bar's text at `steps` env steps."""
        frac = min(1.0, steps / max(self.total, 1))
        done = round(frac * self.width)
        dt = max(time.perf_counter() - self._t0, 1e-9)
        rate = (steps - self.start) / dt
        eta = (self.total - steps) / rate if rate > 0 else float("inf")
        eta_s = f"{eta / 60:.1f} min" if eta != float("inf") else "?"
        return (f"[{'#' * done}{'.' * (self.width - done)}] {steps:,}/{self.total:,} steps  "
                f"{rate:,.0f} steps/s  eta {eta_s}  {self.note}")  # fmt: skip

    def draw(self, steps: int) -> None:
        """Redraw the bar in place."""
        if self.stream is not None:
            self.stream.write("\r" + self.line(steps))
            self.stream.flush()

    def _on_rollout_end(self) -> None:
        # SAC ends a "rollout" every vector step: redraw at most once a second.
        now = time.perf_counter()
        if now - self._last >= 1.0:
            self._last = now
            self.draw(int(self.num_timesteps))

    def _on_step(self) -> bool:
        return True

    def finish(self, steps: int, **_: Any) -> None:
        """Draw the last state and end the line."""
        self.draw(steps)
        if self.stream is not None:
            self.stream.write("\n")
