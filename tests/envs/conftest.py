"""Shared set-up of the env tests: a headless matplotlib backend."""

import os

# "human" rendering must not open a window in CI; Agg draws off-screen.
os.environ.setdefault("MPLBACKEND", "Agg")
