# make run / make test work on a fresh clone with only Python 3.11 and pip.
PYTHON ?= python3.11
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test lint bench gallery clean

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

lint: $(STAMP)
	$(BIN)/ruff check lockctl recorder replay tests bench examples
	$(BIN)/ruff format --check lockctl recorder replay tests bench examples
	$(BIN)/mypy lockctl recorder replay

bench: $(STAMP)
	$(BIN)/python bench/run.py --out bench-results.json

gallery: $(STAMP)
	$(BIN)/python -m lockctl.sim.gallery docs/sim

clean:
	rm -rf $(VENV) build *.egg-info
