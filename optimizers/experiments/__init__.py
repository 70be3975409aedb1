"""Experiments built from many runs or simulations, with their tables and figures.

compare/    several optimisers x seeds at one episode budget (`flock-opt compare`)
reproduce/  the paper's tables and figures (`flock-opt reproduce`), one module per target
nu/         the fraction of solution space nu(gamma) and the phase diagram (`flock-opt nu`)
recipes     what the recipes for other libraries share (examples/benchmark_*.py)
"""
