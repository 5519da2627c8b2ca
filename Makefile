# make eval: install into .venv (if needed) and run the whole workflow on the default config.
# make test: same install, then ruff and the whole test suite.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
JOBS ?= 2

.PHONY: install test eval lint bench clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "reslgan needs Python >= 3.11 (found " + sys.version.split()[0] + "); set PYTHON=python3.11")'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q torch==2.13.0
	$(BIN)/python -m pip install -q -e '.[test,bench]'
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -ra

eval: $(STAMP)
	PATH=$(abspath $(BIN)):$$PATH $(BIN)/snakemake -j$(JOBS) results/eval

lint: $(STAMP)
	PATH=$(abspath $(BIN)):$$PATH $(BIN)/snakemake --lint

bench: $(STAMP)
	$(BIN)/python bench/parse.py
	$(BIN)/python bench/train_step.py
	$(BIN)/python bench/stylize.py

clean:
	rm -rf data results logs benchmarks .snakemake
