# earlybird: `make demo` plans the bundled example, `make test` runs the tests.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean browser serve

$(STAMP): pyproject.toml requirements.lock requirements-dev.lock
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "make: $(PYTHON) not found (set PYTHON=/path/to/python3.11)"; exit 2; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -r requirements.lock -r requirements-dev.lock
	$(BIN)/python -m pip install --quiet --no-deps -e .
	$(BIN)/python -m compileall -q src >/dev/null
	@echo "compiling the search kernels once (about a minute; later runs load them)"
	$(BIN)/python -m earlybird._warm
	@touch $(STAMP)

demo: $(STAMP)
	@mkdir -p out
	$(BIN)/earlybird plan examples/paper-650.json -o out/paper-650-plan.json --plot out/paper-650.png
	$(BIN)/earlybird check examples/paper-650.json out/paper-650-plan.json
	$(BIN)/earlybird report examples/paper-650.json out/paper-650-plan.json -o out/paper-650.html

test: $(STAMP) browser
	$(BIN)/python -m pytest

# Debian's Chromium for the HTML report test (installed when missing and root).
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing chromium (Debian) for the report test"; \
	    apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else echo "chromium not found and not root: the browser test will be skipped"; fi; }

# the web planner on http://127.0.0.1:8765/ (Ctrl-C stops it)
serve: $(STAMP)
	$(BIN)/earlybird serve

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet pyvrp==0.14.1
	$(BIN)/python benchmarks/bench_gap.py
	$(BIN)/python benchmarks/bench_opt.py
	$(BIN)/python benchmarks/bench_tctpa.py
	$(BIN)/python benchmarks/bench_ils.py --parts families,scale --out benchmarks/results/ils-families.md
	$(BIN)/python benchmarks/bench_ils.py --parts top --out benchmarks/results/ils-top.md

clean:
	rm -rf $(VENV) out .pytest_cache
