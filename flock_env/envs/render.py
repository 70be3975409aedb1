"""Rendering of a flock: a 3D matplotlib view with headings, and episode GIFs.

`FlockRenderer.rgb_array` draws off-screen with the Agg canvas (no pyplot, no
window, no global figure state); `FlockRenderer.human` draws the same picture in
a pyplot window (with a non-interactive backend such as Agg it draws nothing
visible and does not fail). `save_gif` writes frames with pillow (in the `dev`
extra); `record_gif` runs one episode of an env made with render_mode="rgb_array".

The view is centred on the flock's centre of mass and spans +-R_break along
each axis, so a breaking-up flock visibly leaves the box. Each agent is a dot
with a short line along its heading; the red arrow is the mean heading.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
Frame = npt.NDArray[np.uint8]

_HEADING_LENGTH = 0.6  # m, length of the heading line drawn at each agent


class FlockRenderer:
    """Draws one flock snapshot.

    Args:
        half_width: Half the side of the view box in m (the env uses R_break).
        width: Image width in pixels.
        height: Image height in pixels.
    """

    def __init__(self, half_width: float, width: int = 480, height: int = 480) -> None:
        if not (np.isfinite(half_width) and half_width > 0):
            raise ValueError(f"half_width must be a finite length > 0, got {half_width!r}")
        if int(width) < 16 or int(height) < 16:
            raise ValueError(f"width and height must be >= 16 pixels, got {width}x{height}")
        self.half_width = float(half_width)
        self.width = int(width)
        self.height = int(height)
        self._agg: Any = None  # (Figure, Axes3D) drawn off-screen
        self._window: Any = None  # (pyplot Figure, Axes3D) of the human mode

    _DPI = 100

    def _draw(self, ax: Any, X: FloatArray, V: FloatArray, title: str) -> None:
        ax.cla()
        c = X.mean(axis=0)
        Y = X - c
        speed = np.linalg.norm(V, axis=1, keepdims=True)
        heading = np.divide(V, speed, out=np.zeros_like(V), where=speed > 0)
        ax.scatter(Y[:, 0], Y[:, 1], Y[:, 2], s=6, c="tab:blue", depthshade=True)
        ax.quiver(
            Y[:, 0], Y[:, 1], Y[:, 2], heading[:, 0], heading[:, 1], heading[:, 2],
            length=_HEADING_LENGTH, color="tab:blue", linewidth=0.6, arrow_length_ratio=0.0,
        )  # fmt: skip
        mean = heading.mean(axis=0)
        norm = np.linalg.norm(mean)
        if norm > 0:
            m = mean / norm * 0.4 * self.half_width
            ax.quiver(0, 0, 0, m[0], m[1], m[2], color="tab:red", linewidth=2.0)
        w = self.half_width
        ax.set_xlim(-w, w)
        ax.set_ylim(-w, w)
        ax.set_zlim(-w, w)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x - x_c (m)", fontsize=7)
        ax.set_ylabel("y - y_c (m)", fontsize=7)
        ax.set_zlabel("z - z_c (m)", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.set_title(title, fontsize=8)

    def rgb_array(self, X: FloatArray, V: FloatArray, title: str = "") -> Frame:
        """Render off-screen.

        Args:
            X: (N, 3) positions in m.
            V: (N, 3) velocities (any unit; only directions are drawn).
            title: Text above the view.

        Returns:
            (height, width, 3) uint8 RGB image.
        """
        if self._agg is None:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            fig = Figure(figsize=(self.width / self._DPI, self.height / self._DPI), dpi=self._DPI)
            FigureCanvasAgg(fig)
            self._agg = (fig, fig.add_subplot(projection="3d"))
        fig, ax = self._agg
        self._draw(ax, X, V, title)
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
        return np.ascontiguousarray(rgba[: self.height, : self.width, :3], dtype=np.uint8)

    def human(self, X: FloatArray, V: FloatArray, title: str = "", fps: float = 10.0) -> None:
        """Draw in a pyplot window and let its event loop run for 1/fps s.

        Args:
            X: (N, 3) positions in m.
            V: (N, 3) velocities.
            title: Text above the view.
            fps: Frames per second of the display.
        """
        import matplotlib.pyplot as plt

        if self._window is None or not plt.fignum_exists(self._window[0].number):
            fig = plt.figure(figsize=(self.width / self._DPI, self.height / self._DPI))
            self._window = (fig, fig.add_subplot(projection="3d"))
        fig, ax = self._window
        self._draw(ax, X, V, title)
        fig.canvas.draw_idle()
        plt.pause(1.0 / fps)

    def close(self) -> None:
        """Close the window (if any) and free the figures."""
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None
        self._agg = None


def save_gif(
    frames: Sequence[npt.ArrayLike], path: str | os.PathLike[str], fps: float = 10.0
) -> Path:
    """Write RGB frames as a looping GIF.

    Args:
        frames: (H, W, 3) uint8 images, at least one, all of the same shape.
        path: Output file.
        fps: Frames per second (10 = real time for the env's 0.1 s steps).

    Returns:
        The path written.

    Raises:
        ImportError: pillow is not installed (install flock-opt[dev]).
        ValueError: No frame, frames of different shapes or not (H, W, 3) uint8.
    """
    try:
        from PIL import Image
    except ImportError as err:  # pragma: no cover - pillow is in the dev extra
        raise ImportError("save_gif needs pillow: pip install 'flock-opt[dev]'") from err
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be > 0, got {fps!r}")
    arrays = [np.asarray(f) for f in frames]
    if not arrays:
        raise ValueError("save_gif needs at least one frame")
    shape = arrays[0].shape
    for k, a in enumerate(arrays):
        if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3 or a.shape != shape:
            raise ValueError(
                f"frame {k} must be a (H, W, 3) uint8 array of shape {shape}, "
                f"got {a.dtype} {a.shape}"
            )
    images = [Image.fromarray(a) for a in arrays]
    out = Path(path)
    images[0].save(
        out,
        save_all=True,
        append_images=images[1:],
        duration=max(1, round(1000.0 / fps)),
        loop=0,
    )
    return out


def record_gif(
    env: Any,
    path: str | os.PathLike[str],
    policy: Callable[[Any], npt.ArrayLike] | npt.ArrayLike,
    *,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    max_steps: int | None = None,
    fps: float | None = None,
) -> Path:
    """Run one episode of `env` and save it as a GIF (one frame per step, plus the reset).

    Args:
        env: A flock env (or any Gymnasium env) made with render_mode="rgb_array".
        path: Output file.
        policy: A constant action (e.g. J = (0.19, 0.895, 1)) or a function obs -> action.
        seed: Reset seed.
        options: Reset options, e.g. {"heading": (1, 0, 0)}.
        max_steps: Stop after this many steps (default: at the episode's end).
        fps: Frames per second; default env.metadata["render_fps"].

    Returns:
        The path written.
    """
    if getattr(env, "render_mode", None) != "rgb_array":
        raise ValueError("record_gif needs an env made with render_mode='rgb_array'")
    act = policy if callable(policy) else (lambda _obs: policy)
    obs, _ = env.reset(seed=seed, options=options)
    frames = [env.render()]
    steps = 0
    while max_steps is None or steps < max_steps:
        obs, _, terminated, truncated, _ = env.step(act(obs))
        frames.append(env.render())
        steps += 1
        if terminated or truncated:
            break
    rate = fps if fps is not None else float(env.metadata.get("render_fps", 10))
    return save_gif(frames, path, fps=rate)
