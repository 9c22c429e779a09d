# Every target builds its own virtual environment from the project's files: nothing but
# Python >= 3.10 is needed on the machine. `make test` and `make lint` install the dev extra
# (which includes the figures and symbolic extras), `make figures` the figures extra, `make
# bench` the symbolic extra (sympy: benchmarks/bench_symbolic.py).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: install test test-nightly mutation figures bench lint clean

# `make mutation`: a seeded random sample of N mutants of the engine (N=0: all of them).
N    ?= 200
SEED ?= 1

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed-dev $(VENV)/.installed-figures $(VENV)/.installed-symbolic: $(VENV)/.installed-%: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[$*]"
	touch $@

install: $(VENV)/.installed-dev

test: $(VENV)/.installed-dev
	MPLBACKEND=Agg $(BIN)/python -m pytest -q -n 2

# the whole suite with the property tests' nightly budget (10,000 fresh examples each)
test-nightly: $(VENV)/.installed-dev
	MPLBACKEND=Agg HYPOTHESIS_PROFILE=nightly $(BIN)/python -m pytest -q -n 2

mutation: $(VENV)/.installed-dev
	MPLBACKEND=Agg $(BIN)/python .ci/mutation.py $(N) $(SEED)

figures: $(VENV)/.installed-figures
	MPLBACKEND=Agg $(BIN)/python -m figures

bench: $(VENV)/.installed-symbolic
	$(BIN)/python -m benchmarks

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check .
	$(BIN)/mypy

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .mypy_cache mutants
