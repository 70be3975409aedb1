"""Reproduce Makiguchi & Inoue: every table and figure of the paper from one command.

    python examples/reproduce_paper.py all --trials 1000 --out reproduce_out
    python examples/reproduce_paper.py table3 --trials 100 --json

The same options as `flock-opt reproduce`; see docs/REPRODUCTION.md for the
targets, the JSON keys and the comparison with the paper. A smoke test that
finishes in well under a minute:

    python examples/reproduce_paper.py all --trials 3 --generations 1 --ga-runs 1 \\
        --ga-trials 2 --survey-weights 2 --param n_agents=30 --param n_samples=2 --nmax 8
"""

from __future__ import annotations

import sys

from optimizers.reproduce import main

if __name__ == "__main__":
    sys.exit(main())
