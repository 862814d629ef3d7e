# Two commands on a fresh machine: `make run` (the service) and `make test` (the tests).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
HOST   ?= 127.0.0.1
PORT   ?= 8000

.PHONY: run test lint format bench clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $@

## Start the service with its embedded defaults (SQLite in ./data, process pool).
run: $(BIN)/.installed
	$(BIN)/ltdsim serve --host $(HOST) --port $(PORT)

## Lint, then every test (browser, PostgreSQL and container tests skip on a laptop
## without those parts; under CI=true a missing part fails instead).
test: $(BIN)/.installed
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest $(PYTEST_ARGS)

lint: $(BIN)/.installed
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(BIN)/.installed
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

## The benchmark of docs/performance.md (QUICK=1 only checks that it works).
bench: $(BIN)/.installed
	$(BIN)/ltdsim bench $(if $(QUICK),--quick,)

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
