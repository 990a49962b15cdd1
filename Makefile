# uuvbench: `make bench` and `make test` do all the set-up on a fresh machine.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
# one BLAS/OpenMP thread per process: the harness parallelises over jobs, not inside numpy
export OPENBLAS_NUM_THREADS=1
export OMP_NUM_THREADS=1
export MKL_NUM_THREADS=1
export MPLBACKEND=Agg

# root installs directly; anyone else through sudo
SUDO   := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: bench test test-explore lint venv clean-venv browser-deps

# The venv is (re)built when missing or older than pyproject.toml.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

# `uuvbench run` exits 2 when some jobs errored or timed out: those are rows in the table, so the
# report still runs; any other failure stops make.
# --force: results/default holds the committed run, which this one replaces (with its report)
bench: $(STAMP)
	$(VENV)/bin/uuvbench run --config benchmark/configs/default.toml --out results/default --force || test $$? -eq 2
	$(VENV)/bin/uuvbench report results/default

# Debian's Chromium and its WebDriver for tests/test_browser.py; nothing to do when both are there
browser-deps:
	@if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then :; else \
	  echo "make browser-deps: installing Debian's chromium and chromium-driver (for tests/test_browser.py)"; \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq chromium chromium-driver; \
	fi

# the browser test must run here (UUVBENCH_REQUIRE_BROWSER=1: a missing browser fails it, never skips it)
test: $(STAMP) browser-deps
	UUVBENCH_REQUIRE_BROWSER=1 $(PY) -m pytest -q -n 2 --timeout=600 --hypothesis-profile=ci

# random examples instead of the fixed ones (slower; for looking for counter-examples, not for CI)
test-explore: $(STAMP)
	$(PY) -m pytest -q -n 2 --timeout=600 --hypothesis-profile=explore

lint: $(STAMP)
	$(VENV)/bin/ruff check .

clean-venv:
	rm -rf $(VENV)
