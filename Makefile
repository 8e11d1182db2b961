# The two commands of the README: `make demo` (the main job) and `make test` (the tests).
# Both make or reuse .venv (Python 3.12, pinned by requirements/lock.txt) and a render device first
# (scripts/bootstrap.sh). `make lock` refreshes the lock (scripts/lock.sh).
SHELL := /bin/bash
VENV ?= .venv
ENV := source $(VENV)/scvla-env.sh
DEMO_ARGS ?=
PYTEST_ARGS ?=

.PHONY: setup demo test test-fast lint doctor tables clean lock

setup:
	@SCVLA_VENV=$(VENV) scripts/bootstrap.sh

demo: setup
	$(ENV) && scvla-demo $(DEMO_ARGS)

test: setup
	$(ENV) && python -m pytest $(PYTEST_ARGS)

test-fast: setup
	$(ENV) && python -m pytest -m "not slow" $(PYTEST_ARGS)

lint: setup
	$(ENV) && ruff check . && ruff format --check .

doctor: setup
	$(ENV) && scvla-doctor

# Regenerate the README's and docs' result tables from docs/results/*.json (a test checks they match).
tables: setup
	$(ENV) && scvla-results-tables

clean:
	rm -rf outputs .pytest_cache

lock:
	scripts/lock.sh
