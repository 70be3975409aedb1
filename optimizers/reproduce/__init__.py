"""Old path of `optimizers.experiments.reproduce` (moved; kept for code that imports it).

`optimizers.reproduce.X` is the module `optimizers.experiments.reproduce.X`
(`python -m optimizers.reproduce.report` still runs).
"""

from optimizers._moved import alias_package
from optimizers.experiments.reproduce import TARGETS, add_parser, build_parser, main, run_targets

alias_package(__name__, "optimizers.experiments.reproduce")

__all__ = ["TARGETS", "add_parser", "build_parser", "main", "run_targets"]
