"""What every reproduction target shares, in one namespace (`common.X` in the targets).

A target is a module with `NAME` (the command-line name), `FILE` (the stem of its
JSON and figure files) and `run(settings) -> dict`, which simulates, writes
`<out>/<FILE>.json` and its PNG figures and returns the JSON payload.

Each name is defined once, in the module that owns it:

    settings   Settings, model_params, params_dict, the paper's constants
    observe    experiment_seeds (common.seeds' tagged streams), observe (batched trials)
    trials     Trials, BorderGamma, gamma_summary (their statistics)
    output     write_json (with the "meta" block), dumps, scaled, Timer
    figures    figure (a PNG per figure, no pyplot), mollweide, plot_gamma_n, plot_r3, ...
    optimizers.evaluation.batch   trial_states (one flock per seed, as reset(seed))
    optimizers.evaluation.stats   ISOTROPIC, mean_sem (NaN-aware, with sd), rate (Wilson)
"""

from __future__ import annotations

from optimizers.evaluation.batch import trial_states
from optimizers.evaluation.stats import ISOTROPIC
from optimizers.evaluation.stats import nan_mean_sem_sd as mean_sem
from optimizers.evaluation.stats import wilson_rate as rate
from optimizers.experiments.reproduce.figures import (
    errorbars,
    figure,
    mark_starlings,
    mollweide,
    plot_best_weights,
    plot_gamma_n,
    plot_generations,
    plot_r3,
    plot_structure,
)
from optimizers.experiments.reproduce.observe import (
    experiment_seeds,
    observe,
    observe_batch,
    progress_bar,
)
from optimizers.experiments.reproduce.output import (
    Timer,
    dumps,
    scaled,
    start_commit,
    write_json,
)
from optimizers.experiments.reproduce.settings import (
    DEFAULT_BORDERS,
    PAPER_OPTIMAL_METRIC_J,
    STARLING,
    STEM_SEP,
    Settings,
    model_params,
    params_dict,
)
from optimizers.experiments.reproduce.trials import (
    BorderGamma,
    Trials,
    border_gamma,
    gamma_summary,
)

__all__ = [
    "DEFAULT_BORDERS",
    "ISOTROPIC",
    "PAPER_OPTIMAL_METRIC_J",
    "STARLING",
    "STEM_SEP",
    "BorderGamma",
    "Settings",
    "Timer",
    "Trials",
    "border_gamma",
    "dumps",
    "errorbars",
    "experiment_seeds",
    "figure",
    "gamma_summary",
    "mark_starlings",
    "mean_sem",
    "model_params",
    "mollweide",
    "observe",
    "observe_batch",
    "params_dict",
    "plot_best_weights",
    "plot_gamma_n",
    "plot_generations",
    "plot_r3",
    "plot_structure",
    "progress_bar",
    "rate",
    "scaled",
    "start_commit",
    "trial_states",
    "write_json",
]
