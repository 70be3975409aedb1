"""Old module paths of moved packages, kept importable (README: changes that break compatibility).

`alias_package("optimizers.reproduce", "optimizers.experiments.reproduce")`
makes `import optimizers.reproduce.X` and `python -m optimizers.reproduce.X`
give the module `optimizers.experiments.reproduce.X` itself: the same module
object (one registry, one set of classes), not a second copy of its code.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
from types import CodeType, ModuleType

__all__ = ["alias_package"]


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds `old.X` as the already-importable `new.X`."""

    def __init__(self, old: str, new: str) -> None:
        self.old, self.new = old, new
        self._specs: dict[str, importlib.machinery.ModuleSpec | None] = {}

    def _target(self, fullname: str) -> str:
        return self.new + fullname[len(self.old) :]

    def find_spec(self, fullname: str, path: object = None, target: object = None) -> object:
        if not fullname.startswith(self.old + "."):
            return None
        real = importlib.util.find_spec(self._target(fullname))
        if real is None:
            return None
        # origin: runpy's sys.argv[0] for `python -m old.X`.
        return importlib.machinery.ModuleSpec(fullname, self, origin=real.origin)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        # The real module; import leaves its __name__ and __file__ as they are.
        module = importlib.import_module(self._target(spec.name))
        self._specs[module.__name__] = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run (`create_module` returned the executed module); undo its new __spec__."""
        module.__spec__ = self._specs.pop(module.__name__, module.__spec__)

    def get_code(self, fullname: str) -> CodeType | None:
        """The new module's code, for `python -m old.X` (runpy)."""
        spec = importlib.util.find_spec(self._target(fullname))
        loader = spec.loader if spec is not None else None
        get_code = getattr(loader, "get_code", None)
        return get_code(self._target(fullname)) if get_code is not None else None


def alias_package(old: str, new: str) -> None:
    """Make the submodules of package `new` importable as `old.X` (idempotent)."""
    if not any(isinstance(f, _Alias) and f.old == old for f in sys.meta_path):
        sys.meta_path.append(_Alias(old, new))
