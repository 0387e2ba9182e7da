# make run / make test work on a fresh clone with only Python 3.11 and pip.
PYTHON ?= python3.11
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test fuzz lint perf bench gallery clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test,cluster]"
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/rovlock live

test: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q

# the property tests (tests/properties) with 10,000 random examples each (make test runs
# them with a few, derandomized); on demand, about 10 minutes on one core
fuzz: $(STAMP)
	HYPOTHESIS_PROFILE=fuzz $(BIN)/python -m pytest -q -p no:cacheprovider tests/properties

lint: $(STAMP)
	$(BIN)/ruff check lockctl recorder replay tests perf examples docs/scripts
	$(BIN)/ruff format --check lockctl recorder replay tests perf examples docs/scripts
	$(BIN)/mypy lockctl recorder replay
	$(BIN)/lint-imports

# the performance benchmarks (perf/); not `rovlock bench`, the paper's experiment
perf: $(STAMP)
	$(BIN)/python perf/run.py --out perf-results.json

bench: perf  # the old name of the target

gallery: $(STAMP)
	$(BIN)/python -m lockctl.sim.gallery docs/sim

clean:
	rm -rf $(VENV) build *.egg-info
