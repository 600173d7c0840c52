# make demo: create .venv, install flexpin, run the paper reproduction.
# make test: same venv, lint (ruff, mypy) and the whole test suite.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (set PYTHON=...)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/flexpin paper

lint: $(STAMP)
	$(VENV)/bin/ruff check flexpin controllers tests examples benchmarks
	$(VENV)/bin/ruff format --check flexpin controllers tests examples benchmarks
	$(VENV)/bin/mypy

test: $(STAMP) lint
	$(PY) -m pytest

bench: $(STAMP)
	$(PY) benchmarks/bench_dynamics.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
