# lbcx developer targets.  `make install && .venv/bin/python run.py`, `make test`.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: install test test-quick lint bench rbc-search tables figures report results ui identify clean

install: $(BIN)/python
	$(BIN)/pip install --quiet --upgrade pip
	# torch first, pinned: the CPU build; an unpinned torch pulls a multi-GB CUDA build.
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e ".[test]"

$(BIN)/python:
	$(PY) -m venv $(VENV)

test:
	$(BIN)/python -m pytest -q

test-quick:
	$(BIN)/python -m pytest -q -m "not slow"

lint:
	$(BIN)/ruff check .

# Every benchmark section beside the paper's numbers: about 2 hours, most of it the MPC-CL and RLC
# training runs.  BENCH_ARGS="opt sim mpc": the solver timings alone, about 10 minutes.
bench:
	$(BIN)/python -m lbcx.cli.bench $(BENCH_ARGS)

# Grid-search the RBC schedules on the training days (paste the YAML into conf/controller/rbc.yaml).
rbc-search:
	$(BIN)/python -m lbcx.cli.tune_rbc

# The paper's tables and figures from the MLflow store (STORE=..., default the embedded one) into OUT=runs/reports/.
STORE ?= sqlite:///runs/mlflow.db
OUT ?= runs/reports
PORT ?= 5000
tables:
	$(BIN)/python -m lbcx.cli.reports tables --store $(STORE) --out $(OUT)

figures:
	$(BIN)/python -m lbcx.cli.reports figures --store $(STORE) --out $(OUT)

report:
	$(BIN)/python -m lbcx.cli.reports report --store $(STORE) --out $(OUT)

# The report for publishing (commit it): STORE=the paper grid's store, ROBUST_STORE=the robustness grid's
# (default: STORE's own runs under a condition), one of them required; OUT_RESULTS=docs/results.
OUT_RESULTS ?= docs/results
results:
	$(if $(filter file,$(origin STORE)),$(if $(ROBUST_STORE),,$(error make results: name the grid's store, \
		STORE=sqlite:////path/to/store.db, or a robustness store alone, ROBUST_STORE=...)))
	$(BIN)/python -m lbcx.cli.reports results $(if $(filter-out file,$(origin STORE)),--store $(STORE)) \
		$(if $(ROBUST_STORE),--robust-store $(ROBUST_STORE)) --out $(OUT_RESULTS)

# MLflow's UI on STORE; prints the address of each experiment's runs table first.  PORT=5000.
ui:
	$(BIN)/python -m lbcx.cli.ui --store $(STORE) --port $(PORT)

# Identify the building's ROM from operating data: DATA=<run id in STORE, or a CSV/parquet trajectory table>,
# into MODEL=runs/identified.yaml (and its figure); then `python run.py building.model=$(MODEL)`.
MODEL ?= runs/identified.yaml
identify:
	MLFLOW_TRACKING_URI=$(STORE) $(BIN)/python -m lbcx.cli.identify $(DATA) --out $(MODEL)

clean:
	rm -rf .pytest_cache .ruff_cache
