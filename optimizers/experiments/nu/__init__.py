"""Beyond the paper: the fraction of solution space nu(gamma) and the phase diagram of J.

    sampler  quasi-random J on the cube, simplex or sphere; how their densities relate
    samples  the per-trial outcomes (Samples), nu(>= gamma) and gamma_c
    bootstrap  bootstraps over seed blocks and trials, reweighting to other supports
    stats    the Analysis: feasible fraction (Wilson), nu, density, gamma_c, trials study
    config   NuConfig, the recorded settings of a run
    files    samples.csv and sessions.jsonl of a run directory
    run      a resumable run directory of J x trials in seed blocks (`run_nu`)
    plots    nu curves, the trials study, the phase diagram on (J1/J3, J2/J3)
    cli      the `flock-opt nu` subcommand (plugged into optimizers.cli.SUBCOMMANDS)

docs/BEYOND.md has the definitions, the results and their commands.
"""

from __future__ import annotations

from optimizers.experiments.nu.cli import add_parser

__all__ = ["add_parser"]
