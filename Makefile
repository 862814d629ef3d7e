# Two commands on a fresh machine: `make run` (the service) and `make test` (the tests).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
NODE_BIN := node_modules/.bin
HOST   ?= 127.0.0.1
PORT   ?= 8000

.PHONY: run check test lint typecheck typecheck-py typecheck-js test-js format bench clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $@

# The JavaScript tools (eslint, prettier, typescript) at the exact versions of package-lock.json.
node_modules/.installed: package.json package-lock.json
	npm ci --no-audit --no-fund
	touch $@

## Start the service with its embedded defaults (SQLite in ./data, process pool).
run: $(BIN)/.installed
	$(BIN)/ltdsim serve --host $(HOST) --port $(PORT)

## The loop while working (docs/testing.md): lint, type checks, the page's unit tests and
## the unit tier (no server, no database, no browser); a few minutes.
check: lint typecheck test-js
	$(BIN)/python -m pytest tests/unit -n auto $(PYTEST_ARGS)

## Lint, type checks, then every test of every tier: unit, integration (real servers, SQLite
## and PostgreSQL), browser (Playwright + Chromium), deploy (containers, Dask). Browser,
## PostgreSQL and container tests skip on a laptop without those parts; under CI=true a
## missing part fails instead. Unit, integration and browser each run on every core (each
## test has its own server, port, data folder and database; --dist loadscope keeps a
## module's shared server on one worker); integration and browser stay apart, since a
## worker that drove Playwright cannot asyncio.run a load test after it. Deploy runs alone:
## its containers and Dask cluster take the machine.
test: lint typecheck test-js
	$(BIN)/python -m pytest tests/unit -n auto --durations=15 $(PYTEST_ARGS)
	$(BIN)/python -m pytest tests/integration -n auto --dist loadscope --durations=25 $(PYTEST_ARGS)
	$(BIN)/python -m pytest tests/browser -n auto --dist loadscope --durations=15 $(PYTEST_ARGS)
	$(BIN)/python -m pytest tests/deploy --durations=15 $(PYTEST_ARGS)

## Every language in the tree: ruff for Python, eslint and prettier for web/.
lint: $(BIN)/.installed node_modules/.installed
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(NODE_BIN)/eslint web tests/unit/web
	$(NODE_BIN)/prettier --check web tests/unit/web

## Python and JavaScript type-checked: mypy over engine/ and app/ (pyproject.toml), and
## TypeScript's checker over the page's JSDoc (tsconfig.json, no emit).
typecheck: typecheck-py typecheck-js

typecheck-py: $(BIN)/.installed
	$(BIN)/mypy

typecheck-js: node_modules/.installed
	$(NODE_BIN)/tsc -p .

## The unit tests of the page's pure modules (units, schema, model, CSV, figure builders).
test-js: node_modules/.installed
	node --test tests/unit/web/

format: $(BIN)/.installed node_modules/.installed
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .
	$(NODE_BIN)/prettier --write web tests/unit/web

## The benchmark of docs/performance.md (QUICK=1 only checks that it works).
bench: $(BIN)/.installed
	$(BIN)/ltdsim bench $(if $(QUICK),--quick,)

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache node_modules
