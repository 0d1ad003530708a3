# dlo-drake: the two commands of the README are `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test stress-test soak bench clean

setup: $(STAMP)

# Re-install only when the package metadata changes; an editable install follows the sources.
$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

demo: setup
	$(BIN)/dlo-drake run diagrams/mass_spring.yaml --scenario OC1 --out runs/demo

test: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	MPLBACKEND=Agg $(BIN)/python -m pytest -q

# `make test` three times in a row beside two CPU-bound processes (always stopped after), with
# each run's wall time: tests that pass only on an idle machine fail here.
stress-test: setup
	.ci/stress_test.sh --runs 3 --loads 2 -- $(MAKE) --no-print-directory test

# The long reliability runs: the 100,000-iteration soak (a few minutes), progress shown.
soak: setup
	MPLBACKEND=Agg $(BIN)/python -m pytest -q -s -m soak tests/reliability

bench: setup
	$(BIN)/python -m pip install --quiet -e '.[test,bench]'
	$(BIN)/python benchmarks/run.py

clean:
	rm -rf runs .pytest_cache
