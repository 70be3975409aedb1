"""Old path of `optimizers.experiments.nu` (moved; kept for code that imports it).

`optimizers.nu.X` is the module `optimizers.experiments.nu.X`
(`python -m optimizers.nu.report` still runs).
"""

from optimizers._moved import alias_package
from optimizers.experiments.nu import add_parser

alias_package(__name__, "optimizers.experiments.nu")

__all__ = ["add_parser"]
