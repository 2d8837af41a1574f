# earlybird: `make demo` plans the bundled example, `make test` runs the tests.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml requirements.lock requirements-dev.lock
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "make: $(PYTHON) not found (set PYTHON=/path/to/python3.11)"; exit 2; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -r requirements.lock -r requirements-dev.lock
	$(BIN)/python -m pip install --quiet --no-deps -e .
	@touch $(STAMP)

demo: $(STAMP)
	@mkdir -p out
	$(BIN)/earlybird plan examples/paper-650.json -a gap --objective ac -o out/paper-650-plan.json --plot out/paper-650.png
	$(BIN)/earlybird check examples/paper-650.json out/paper-650-plan.json

test: $(STAMP)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet pyvrp==0.14.1
	$(BIN)/python benchmarks/bench_gap.py --out benchmarks/results/gap.md

clean:
	rm -rf $(VENV) out .pytest_cache
