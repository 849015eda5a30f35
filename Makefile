# Two commands on a fresh machine with Python 3.11 and pip: `make demo`, `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

## Runs the default scenario (the paper's experiment) into out/kawasaki_experiment.
demo: $(STAMP)
	$(BIN)/coop simulate --scenario kawasaki_experiment --out out/kawasaki_experiment

## Runs the test suite, spread over the machine's two cores (tests/conftest.py says how).
test: $(STAMP)
	$(BIN)/pytest -q -n 2 --dist loadgroup

## Benchmarks (wall-time ratios; not part of the tests): prints the tables, writes out/bench.json.
bench: $(STAMP)
	$(BIN)/coop bench

clean:
	rm -rf $(VENV) out
