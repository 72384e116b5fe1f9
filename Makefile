# The two commands of README.md. Each sets up its own virtual environment on first use.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: run test lint bench derive

$(BIN)/hybridlab: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $@

# The main job: HS1 distributed (every lab role its own zenoh process) against the monolithic RS and HS1.
run: $(BIN)/hybridlab
	$(BIN)/hybridlab run --system HS1 --omega 1.75 --duration 20 --dt 1e-3 --out runs/

# ruff, mypy, then the tests (among them tests/test_layers.py: the layers import only downward)
test: $(BIN)/hybridlab
	$(BIN)/ruff check .
	$(BIN)/mypy .
	$(BIN)/python -m pytest

bench: $(BIN)/hybridlab
	$(BIN)/python benchmarks/bench_monolithic.py --duration 1000 --omega 1.75 --system HS1

derive: $(BIN)/hybridlab
	$(BIN)/hybridlab derive
