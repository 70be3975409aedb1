"""optimizers/_moved.py: old module paths of moved packages give the moved modules."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("optimizers.reproduce.common", "optimizers.experiments.reproduce.common"),
        ("optimizers.reproduce.report", "optimizers.experiments.reproduce.report"),
        ("optimizers.nu.stats", "optimizers.experiments.nu.stats"),
    ],
)
def test_old_submodule_path_is_the_same_module(old, new):
    a, b = importlib.import_module(old), importlib.import_module(new)
    assert a is b
    assert a.__name__ == new and a.__spec__.name == new  # its own identity is untouched


def test_old_package_paths_reexport_the_public_names():
    import optimizers.experiments.nu as nu
    import optimizers.experiments.reproduce as rep
    import optimizers.nu as old_nu
    import optimizers.objective as old_obj
    import optimizers.reproduce as old_rep
    from optimizers import FlockObjective

    assert old_obj.FlockObjective is FlockObjective
    assert old_rep.main is rep.main and old_rep.TARGETS is rep.TARGETS
    assert old_nu.add_parser is nu.add_parser


def test_an_unknown_old_submodule_still_fails():
    import optimizers.reproduce  # noqa: F401  (installs the alias)

    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("optimizers.reproduce.no_such_module")


def test_python_dash_m_of_an_old_path_runs_the_new_module():
    out = subprocess.run(
        [sys.executable, "-m", "optimizers.reproduce.report", "--help"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "reproduce JSON" in out.stdout
