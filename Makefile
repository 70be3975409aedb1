# Two commands do all set-up on a fresh clone with only python3 and make:
#   make demo   creates .venv, installs flock-opt and runs the main job on defaults
#   make test   creates .venv, installs flock-opt with the test extras and runs pytest
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test test-slow bench bench-quick lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# The CPU build of torch first: a bare torch requirement (from stable-baselines3)
	# would otherwise pull a multi-GB CUDA build.
	$(BIN)/python -m pip install --quiet "torch==2.13.0"
	$(BIN)/python -m pip install --quiet -e ".[rl,ray,dev]"
	touch $(STAMP)

# The main job on defaults: the paper's Case 3 weights on 32 trials, then the
# paper's GA against CMA-ES at an equal budget of 960 episodes (4 trials per
# evaluation) on 2 seeds, judged on 32 held-out trials (runs/demo/summary.md;
# re-running reuses finished runs). 960 episodes is where the GA has finished
# its initialisation (at most 20 rounds x 10 candidates x 4 trials = 800
# episodes) and run a few generations. It took 1 min 19 s on a quiet 2-core
# machine (README.md).
DEMO_BUDGET ?= 960
demo: $(STAMP)
	$(BIN)/python -m flock_env.demo
	@echo
	@echo "flock-opt demo: the paper's GA against CMA-ES, $(DEMO_BUDGET) episodes per run, 4 trials per evaluation, seeds 0 and 1."
	@echo "Each run recommends its best feasible candidate; the table's headline is that candidate's gamma(1) on 32 held-out trials."
	$(BIN)/flock-opt compare --optimizers ga,cmaes --seeds 2 --budget-episodes $(DEMO_BUDGET) \
		--trials 4 --heldout-trials 32 --out runs/demo

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

# Every row of docs/PERFORMANCE.md's speed table in one run (17-33 minutes on a
# 2-core machine, by the host's phase; most of it `reproduce all --trials 1000`); bench-quick is
# a smoke run of the same rows without the GA and reproduce timings.
bench: $(STAMP)
	$(BIN)/python -m benchmarks.all --reproduce

bench-quick: $(STAMP)
	$(BIN)/python -m benchmarks.all --quick

lint: $(STAMP)
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
