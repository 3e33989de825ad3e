# Two commands on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test

.PHONY: demo test lint bench clean setup setup-test browser fresh-clone

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(TEST_STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP) $@

setup: $(STAMP)

setup-test: $(TEST_STAMP)

demo: $(STAMP)
	$(BIN)/nseca reproduce --out nseca-report

browser:
	@bash scripts/ensure_browser.sh

# The real-time tests (a host loop and the emulator over a pty) run in a process of
# their own: a test process that has run a thousand other tests holds threads and a heap
# that stall a 1 kHz loop past the board's 20 ms watchdog.
REALTIME_TESTS := tests/test_realtime.py tests/test_emulator.py

test: $(TEST_STAMP) browser
	$(BIN)/ruff check src tests benchmarks scripts
	$(BIN)/python -m pytest $(addprefix --ignore=,$(REALTIME_TESTS))
	$(BIN)/python -m pytest $(REALTIME_TESTS)

# Clone the committed tree into an empty temporary folder and run a fast subset there:
# proves the repository stands alone (nothing read from beside it).
fresh-clone: $(TEST_STAMP)
	$(BIN)/python -m pytest -q tests/test_fresh_clone.py

lint: $(TEST_STAMP)
	$(BIN)/ruff check src tests benchmarks scripts

bench: $(TEST_STAMP)
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b; done

clean:
	rm -rf $(VENV) nseca-report .pytest_cache
