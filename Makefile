# Quick start: `make demo` and `make test`. Both run the idempotent setup first.
VENV := .venv
BIN := $(VENV)/bin
export RASA_TELEMETRY_ENABLED := false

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
	$(BIN)/python -m pytest -q

test: lint typecheck pytest

# The quick loop while working: no test that starts processes or a browser (`slow`).
test-fast: setup
	$(BIN)/python -m pytest -q -m "not slow"

bench: setup
	$(BIN)/apprentice bench all

clean:
	rm -rf $(VENV) .venv-rasa .mypy_cache .ruff_cache .pytest_cache
