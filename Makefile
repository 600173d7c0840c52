# make demo: create .venv, install flexpin, run the paper reproduction (results/paper/).
# make test: same venv, lint (ruff, mypy) and the whole test suite.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

# one BLAS thread: the matrices are tiny and threads only contend on 2 cores
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	@test -n "$(PYTHON)" || { echo "need python3.11 (or set PYTHON=...)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/flexpin paper --jobs 2

lint: $(STAMP)
	$(VENV)/bin/ruff check flexpin controllers tests examples benchmarks
	$(VENV)/bin/ruff format --check flexpin controllers tests examples benchmarks
	$(VENV)/bin/mypy

test: $(STAMP) lint
	$(PY) -m pytest

bench: $(STAMP)
	$(PY) benchmarks/bench_dynamics.py
	$(PY) benchmarks/bench_controllers.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
