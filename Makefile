# The two set-up commands of the README. Each creates .venv when it is missing
# and (re)installs the package in editable mode when pyproject.toml changes.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,dask,urdf,baselines,oracle,descriptions,correspondence,ros]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/lpa reproduce learn twolink linksweep threedof trajectory --scale quick --jobs 2 --out results
	@echo "Reproduction report: results/report.md (one folder per experiment in results/)"

test: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q

lint: $(STAMP)
	$(BIN)/ruff check src tests bench
	$(BIN)/ruff format --check src tests bench

clean:
	rm -rf $(VENV) results .pytest_cache
