# Quick start: `make demo` and `make test`. Both run the idempotent setup first.
VENV := .venv
BIN := $(VENV)/bin
export RASA_TELEMETRY_ENABLED := false
# pytest-xdist workers, one test module each (--dist loadfile keeps a module's process fixtures in one
# worker). The suite waits on processes and real-time audio half of the time: 2 workers on 2 cores
# took it from ~17 to ~8 minutes. `make pytest TEST_WORKERS=0` runs it in one process.
TEST_WORKERS ?= 2
PYTEST := $(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile

.PHONY: setup demo test test-fast lint typecheck pytest bench clean

setup:
	@bash scripts/setup.sh

demo: setup
	$(BIN)/apprentice demo

lint: setup
	$(BIN)/ruff check dialogue nlu vision gwr bridge tests
	$(BIN)/ruff format --check dialogue nlu vision gwr bridge tests

typecheck: setup
	$(BIN)/mypy

pytest: setup
	$(PYTEST)

test: lint typecheck pytest

# The quick loop while working: no test that starts processes or a browser (`slow`).
test-fast: setup
	$(PYTEST) -m "not slow"

bench: setup
	$(BIN)/apprentice bench all

clean:
	rm -rf $(VENV) .venv-rasa .mypy_cache .ruff_cache .pytest_cache
