# crosschain: derive/ -> generated/ -> crosschain/.  `make test` is what CI runs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
DERIVE_STAMP := $(VENV)/.derive-installed
export PYTHONHASHSEED := 0
export MPLBACKEND := Agg
PYTEST_WORKERS ?= 2

.PHONY: venv venv-derive generate check-generated check-install lint test test-fast test-slow demo montecarlo montecarlo-memory \
        montecarlo-ci reach-time-1e6 bench bench-ci docs clean sphere-sweep demo-sphere steer-sweep systems-sweep steer-compare \
        digital-sweep bench-digital robustness physics-sweep demo-ballplate shortest-table

# test-fast leaves out the files that re-derive with SymPy or run long closed-loop sweeps; make test runs them
FAST_SKIP := --ignore=tests/test_derive.py --ignore=tests/test_properties.py --ignore=tests/test_simulate.py \
             --ignore=tests/test_tuning.py --ignore=tests/test_montecarlo.py --ignore=tests/test_optimal.py \
             --ignore=tests/test_lie.py

venv: $(STAMP)
venv-derive: $(DERIVE_STAMP)

# What derive/ imports (numpy, casadi, sympy) goes in first, at the pinned versions the full install
# keeps: make test checks generated/ with it while the rest of the environment installs.
$(DERIVE_STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt numpy casadi sympy
	touch $(DERIVE_STAMP)

# The generated/ -> crosschain._generated mapping needs setuptools' editable finder, whose install
# prints an informational note ("Editable installation. Please be careful ..."); silence only that.
$(STAMP): $(DERIVE_STAMP)
	PYTHONWARNINGS="ignore:Editable installation" $(PY) -m pip install --quiet -c constraints.txt -e ".[dev]"
	touch $(STAMP)

generate: venv-derive          ## rewrite generated/ from the SymPy derivation
	$(PY) -m derive

check-generated: venv-derive   ## fail, naming the files, if generated/ is stale
	PYTHONHASHSEED=12345 $(PY) -m derive --check  # another hash seed than make generate's: no set-order dependence

check-install: venv            ## non-editable install into a fresh venv, import from elsewhere
	$(PY) tools/check_install.py

lint: venv
	$(PY) -m ruff check derive crosschain tests bench tools docs

test-fast: venv                ## under a minute: the runtime, backends, CLI and generated code (no SymPy sweeps)
	$(PY) -m pytest -q -m "not slow" $(FAST_SKIP)

test-slow: venv                ## the tests marked @pytest.mark.slow (make test deselects them)
	$(PY) -m pytest -q -m slow || test $$? -eq 5  # 5: none collected, i.e. no test is marked slow

# the suite on every core (pytest-xdist; CI has 2): the tests share no state but the compiled-library cache,
# which is written atomically
# the checks before and after pytest run two at a time (each is mostly one core); check-generated
# needs only SymPy, so it runs while the rest of the environment installs
test: venv-derive              ## everything CI runs (incl. the docs build)
	$(MAKE) --no-print-directory -j2 --output-sync=target check-generated lint
	$(PY) -m pytest -q -m "not slow" -n $(PYTEST_WORKERS)
	$(MAKE) --no-print-directory -j2 --output-sync=target docs montecarlo-ci bench-ci check-install

demo: venv                     ## reproduce Section IV: timeline, Figs. 6-9, the other figures and a GIF in out/
	$(PY) -m crosschain paper --out out

montecarlo: venv               ## the full Monte-Carlo suite: out/montecarlo.json, the tables of docs/montecarlo_suite.md
	mkdir -p out
	$(PY) -m crosschain montecarlo --suite full --jobs 2 --json > out/montecarlo.json; status=$$?; \
	  $(PY) tools/montecarlo_tables.py out/montecarlo.json --doc docs/montecarlo_suite.md && exit $$status

montecarlo-ci: venv            ## small, seeded Monte-Carlo runs: hybrid, and sampled on large states
	$(PY) -m crosschain montecarlo --n 200 --seed 1 --box 2 --jobs 2
	$(PY) -m crosschain montecarlo --n 20 --seed 5 --box 10 --alpha 0.5 --gamma 0 --method sampled --jobs 2
	$(PY) -m crosschain montecarlo --n 20 --seed 7 --box 2 --method sampled --dt 1e-2 --jobs 2

reach-time-1e6: venv           ## reach-time distribution of the default law, 1e6 states of box 2 (~1-2 min)
	mkdir -p out
	$(PY) tools/reach_time_1e6.py --n 1000000 --seed 20240 --jobs 2 --json out/reach_time_1e6.json \
	  --figure docs/figures/montecarlo_reach_time_1e6.png --doc docs/montecarlo.md

montecarlo-memory: venv        ## memory and states/s of the streamed Monte-Carlo at 1e5, 1e6, 1e7 states (~15 min)
	mkdir -p out
	$(PY) tools/montecarlo_memory.py --sizes 100000 1000000 10000000 --exact-sizes 100000 1000000 \
	  --jobs 2 --json out/montecarlo_memory.json

digital-sweep: venv            ## DigitalController targets on the full suites, both dt (long): out/digital_sweep.json
	mkdir -p out
	$(PY) tools/digital_sweep.py --jobs 2 --out out/digital_sweep.json --doc docs/digital_sweep.md

bench-digital: venv            ## the digital controller's step cost (Python and C)
	$(PY) bench/digital.py

bench: venv                    ## benchmarks: bench/results.json and the README table
	$(PY) bench/run.py

bench-ci: venv                 ## the benchmark suite at small sizes (the derivation's stages: make check-generated times them)
	$(PY) bench/run.py --quick --skip derive --out bench/tmp/results.json

shortest-table: venv         ## rewrite crosschain/systems/_data/shortest16.npy: shortest plans of (1) that seed steering (~10 min)
	nice $(PY) tools/shortest_table.py --n 2000 --seed 21 --jobs 2

sphere-sweep: venv            ## the sphere: 1,000 states + 100 pairs + 200 near, replayed: out/sphere_sweep.json
	mkdir -p out
	$(PY) tools/sphere_sweep.py --out out/sphere_sweep.json

steer-sweep: venv             ## every machine: 1,000 seeded pairs a set, each plan replayed by DOP853: out/steer_sweep.json
	mkdir -p out
	nice -n 10 $(PY) tools/steer_sweep.py --n 1000 --jobs 2 --out out/steer_sweep.json --doc docs/steering.md

systems-sweep: steer-sweep    ## the issue's name of the steering sweep of every machine

steer-compare: venv           ## steer against IPOPT shortest paths, the snake's 5 m, the trailer's start: out/steer_compare.json
	mkdir -p out
	nice -n 10 $(PY) tools/steer_compare.py --n 5 --published --out out/steer_compare.json --doc docs/steering.md

demo-sphere: venv             ## the rolling sphere steered: out/sphere.gif, out/sphere.png, the table
	mkdir -p out
	$(PY) -m crosschain sphere --q0 1.5,-1,0.5,0.5,0.5,0.5 --target 0,0,1,0,0,0 --gif out/sphere.gif \
	  --plot out/sphere.png
	$(PY) -m crosschain sphere --q0 0.05,-0.04,0.9950,0.0998,0,0 --plot out/sphere_local.png

physics-sweep: venv           ## Steering on the MuJoCo ball-plate and on perturbed kinematics: docs/physics.md tables
	mkdir -p out
	nice -n 10 $(PY) tools/physics_sweep.py --jobs 2 --json out/physics_sweep.jsonl --doc docs/physics.md

demo-ballplate: venv          ## the ball-plate in MuJoCo steered by the feedback: out/ballplate.gif, out/ballplate.png
	mkdir -p out
	$(PY) -m crosschain sphere --plant mujoco --radius 0.05 --q0 0.15,-0.1,0.5,0.5,0.5,0.5 --tol 1e-6 \
	  --gif out/ballplate.gif --plot out/ballplate.png

robustness: venv               ## the machine's imperfections, input limit and noise: docs/robustness.md tables and figures
	mkdir -p out
	nice -n 10 $(PY) tools/imperfections.py --jobs 2 --doc docs/robustness.md --fig docs/figures/robustness_machine.png \
	  --json out/robustness_machine.json
	nice -n 10 $(PY) tools/robustness.py --jobs 2 --doc docs/robustness.md --fig docs/figures/robustness.png \
	  --json out/robustness.json

clean:
	rm -rf $(VENV) out bench/tmp .pytest_cache .ruff_cache build *.egg-info docs/_build docs/reference docs/auto_examples

docs: venv                     ## the documentation site: docs/_build/html (warnings are errors)
	$(PY) -m sphinx -W --keep-going -q -b html docs docs/_build/html
