"""The kernel's three thread drivers give bit-identical results, whatever the batch."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from flock_env import MetricParams, TopologicalParams
from flock_env._kernels import choose_driver
from flock_env.dynamics import initial_state, simulate


@pytest.mark.parametrize(
    "params",
    [
        MetricParams(n_agents=40),
        TopologicalParams(n_agents=40, r0_std=0.3, nearest_separation=True),
    ],
    ids=["metric", "topological"],
)
def test_drivers_agree_bit_for_bit(params: MetricParams | TopologicalParams) -> None:
    state = initial_state(params, 3, np.random.default_rng(4))
    r0 = state[2] if len(state) == 3 else None
    J = np.random.default_rng(5).uniform(size=(3, params.n_agents, params.n_weights))
    runs = [
        simulate(state[0], state[1], J, params, 25, r0, driver=d)
        for d in ("serial", "flocks", "agents")
    ]
    for other in runs[1:]:
        for a, b in zip(runs[0], other, strict=True):
            np.testing.assert_array_equal(a, b)
    # Flock 1 simulated alone equals flock 1 of the batch.
    alone = simulate(
        state[0][1:2], state[1][1:2], J[1:2], params, 25, None if r0 is None else r0[1:2]
    )
    np.testing.assert_array_equal(alone.X[0], runs[1].X[1])
    np.testing.assert_array_equal(alone.min_nn[0], runs[1].min_nn[1])


def test_auto_choice() -> None:
    assert choose_driver(64, 100, 1) == "serial"
    assert choose_driver(64, 100, 2) == "flocks"
    assert choose_driver(1, 100, 2) == "serial"
    assert choose_driver(1, 3000, 2) == "serial"  # one flock: never a region per frame


def test_unknown_driver_raises() -> None:
    p = MetricParams(n_agents=10)
    X, V = initial_state(p, 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="driver"):
        simulate(X, V, np.ones((1, 3)), p, 1, driver="gpu")


# ------------------------------------------------------- cell lists and grid k-NN


def _grid_case(case: str, model: str) -> tuple[MetricParams | TopologicalParams, tuple, np.ndarray]:
    """A state of one of the degenerate or random cases for the grid tests."""
    N = {"two_agents": 2, "random": 450}.get(case, 120)
    kw: dict[str, object] = {"n_c": 1} if (model != "metric" and N == 2) else {}
    if model == "metric":
        p: MetricParams | TopologicalParams = MetricParams(n_agents=N)
    else:
        p = TopologicalParams(n_agents=N, r0_std=0.4, separation="unit", **kw)
    rng = np.random.default_rng(zlib.crc32(f"{case}-{model}".encode()))
    state = list(initial_state(p, 2, rng))
    X = state[0]
    if case == "coincident":
        X[0, 1] = X[0, 0]
        X[1, 5:9] = X[1, 30]
    elif case == "isolated":
        X[:, 0] += np.array([300.0, -50.0, 20.0])
    elif case == "two_agents":
        X[:, 1] = X[:, 0] + np.array([0.3, 0.1, -0.2])
    elif case == "sparse":
        X *= 4.0  # many agents without a neighbour within R or a cell
    J = rng.uniform(size=(2, N, p.n_weights))
    return p, tuple(state), J


GRID_CASES = ("random", "coincident", "isolated", "two_agents", "sparse")


@pytest.mark.parametrize("model", ["metric", "topological"])
@pytest.mark.parametrize("case", GRID_CASES)
def test_grid_equals_all_pairs(model: str, case: str) -> None:
    """The cell list (metric) and grid k-NN (topological) give the all-pairs results
    to 1e-10 (the same neighbours; sums in another order), with every driver."""
    p, state, J = _grid_case(case, model)
    r0 = state[2] if len(state) == 3 else None
    pairs = simulate(state[0], state[1], J, p, 12, r0, search="pairs")
    for driver in ("serial", "flocks", "agents"):
        grid = simulate(state[0], state[1], J, p, 12, r0, search="grid", driver=driver)
        for a, b in zip(pairs, grid, strict=True):
            assert np.isfinite(b).all()
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-10)


def test_grid_drivers_agree_bit_for_bit() -> None:
    for p in (MetricParams(n_agents=420), TopologicalParams(n_agents=420, r0_std=0.3)):
        state = initial_state(p, 2, np.random.default_rng(9))
        r0 = state[2] if len(state) == 3 else None
        J = np.random.default_rng(3).uniform(size=(2, p.n_agents, p.n_weights))
        runs = [
            simulate(state[0], state[1], J, p, 8, r0, driver=d)
            for d in ("serial", "flocks", "agents")
        ]
        for other in runs[1:]:
            for a, b in zip(runs[0], other, strict=True):
                np.testing.assert_array_equal(a, b)


def test_no_compiled_callee_gets_a_bare_int_or_bool_constant() -> None:
    """Constant arguments to compiled callees are np.int64(0), np.bool_(False) (docs/MODEL.md).

    numba types a bare 0 or False passed to a compiled (not inlined) function as
    a literal and compiles another version of the callee for it beside the one
    for int64 or bool (until session 16 a second `_advance_flock`, `_frame`,
    `_finish`, `_min_nn2`, `_search`, `_neighbours`, about 80 s more of a cold
    compilation): more compilation, and a version that may round differently
    from the other drivers'. A check of the source, since callees loaded from
    numba's cache list no signatures.
    """
    import ast
    import inspect
    import textwrap

    import numba

    from flock_env import _grid, _kernels, _measure

    modules = {"_kernels": _kernels, "_measure": _measure, "_grid": _grid}

    def compiled(mod: object, name: str) -> bool:
        fn = getattr(mod, name, None)
        return isinstance(fn, numba.core.registry.CPUDispatcher) and (
            fn.targetoptions.get("inline", "never") != "always"
        )

    bad = []
    for mod_name, mod in modules.items():
        for name, fn in vars(mod).items():
            if not isinstance(fn, numba.core.registry.CPUDispatcher):
                continue
            tree = ast.parse(textwrap.dedent(inspect.getsource(fn.py_func)))
            for call in ast.walk(tree):
                if not isinstance(call, ast.Call):
                    continue
                f = call.func
                if isinstance(f, ast.Name):
                    target = compiled(mod, f.id)
                elif isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name):
                    target = f.value.id in modules and compiled(modules[f.value.id], f.attr)
                else:
                    target = False
                for arg in call.args if target else []:
                    if isinstance(arg, ast.Constant) and isinstance(arg.value, (bool, int)):
                        bad.append(f"{mod_name}.{name}: {ast.unparse(call)[:80]}")
    assert not bad, bad


def test_unknown_search_raises() -> None:
    p = MetricParams(n_agents=10)
    X, V = initial_state(p, 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="search"):
        simulate(X, V, np.ones((1, 3)), p, 1, search="tree")


def test_load_rule_leaves_threads_to_free_cpus(monkeypatch: pytest.MonkeyPatch) -> None:
    """`_threads`: no more threads than CPUs left free by other processes, at least one."""
    from flock_env import _kernels, _threads

    monkeypatch.setattr(_threads, "usable_cpus", lambda: 2)
    monkeypatch.setattr(_threads, "LOAD_AWARE", True)
    monkeypatch.setattr(_threads.numba, "get_num_threads", lambda: 2)
    long = _threads.LONG_REGION_S
    for others, free in ((0.0, 2), (0.4, 2), (1.0, 1), (2.0, 1), (9.0, 1)):
        monkeypatch.setattr(_threads, "other_load", lambda o=others: o)
        assert _threads.free_cpus() == free
        assert _threads.region_threads(64, 0.1 * long) == free  # short: the free CPUs
        assert _kernels.choose_threads(64, 100, 0.1 * long) == free
        assert _threads.region_threads(64, long) == 2  # long: every usable CPU
        assert _threads.region_threads(1, long) == 1  # never more threads than flocks
    # The kernels' estimate: an env step of 16 flocks, a metric interval of 64
    # (20 frames), a topological one with its measurement and 50 frames of 64 flocks
    # are short; a topological interval of 512 flocks is long (docs/MODEL.md,
    # "Threads"; `make bench`'s under-load rows).
    from flock_env import _measure

    def interval(model: int, B: int) -> float:
        return _kernels.region_work(model, B, 100, 20) + B * 100 * _measure.MEASURE_COST_S

    assert _kernels.region_work(0, 16, 100, 20) < interval(0, 64) < long
    assert interval(1, 64) < long
    assert _kernels.region_work(0, 64, 100, 50) < long
    assert _kernels.region_work(1, 64, 100, 50) < long
    assert long <= interval(1, 512)
    monkeypatch.setattr(_threads, "LOAD_AWARE", False)
    assert _threads.free_cpus() == 2  # the other processes ignored


def test_load_probe_counts_other_processes_only() -> None:
    """The sampled load of other processes is a finite number >= 0 (0 without /proc)."""
    from flock_env import _threads

    load = _threads.other_load()
    assert np.isfinite(load) and load >= 0.0
    assert _threads._own_running() >= 1  # the thread asking is running
