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

test: $(STAMP) browser lint
	EARLYBIRD_REQUIRE_BROWSER=1 $(BIN)/python -m pytest

# Debian's Chromium for the browser tests (installed when missing and root). Another
# apt (an unattended upgrade) may hold its lock: wait for it, try three times, and if
# Chromium still cannot be installed, say so loudly: the browser tests then fail (the
# page must not go untested behind a skip line).
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing chromium (Debian) for the browser tests"; \
	    for attempt in 1 2 3; do \
	      apt-get -o DPkg::Lock::Timeout=120 update -qq >/dev/null 2>&1 && \
	      DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=120 install -y -qq \
	        chromium >/dev/null 2>&1 && break; \
	      echo "apt-get failed (attempt $$attempt of 3; another apt holding its lock?)"; \
	      sleep 20; \
	    done; \
	  fi; \
	  command -v chromium >/dev/null 2>&1 || { \
	    echo "**********************************************************************"; \
	    echo "* chromium could not be installed: the browser tests will FAIL.      *"; \
	    echo "* (apt-get install chromium as root, then make test again)           *"; \
	    echo "**********************************************************************"; }; }

# the web planner on http://127.0.0.1:8765/ (Ctrl-C stops it)
serve: $(STAMP)
	$(BIN)/earlybird serve

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/mypy
	cd src && ../$(BIN)/lint-imports ../pyproject.toml

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet pyvrp==0.14.1
	$(BIN)/python benchmarks/bench_gap.py
	$(BIN)/python benchmarks/bench_opt.py
	$(BIN)/python benchmarks/bench_tctpa.py
	$(BIN)/python benchmarks/bench_ils.py --parts families,scale --out benchmarks/results/ils-families.md
	$(BIN)/python benchmarks/bench_ils.py --parts top --out benchmarks/results/ils-top.md

clean:
	rm -rf $(VENV) out .pytest_cache
