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

.PHONY: bench test test-explore lint venv clean-venv

# The venv is (re)built when missing or older than pyproject.toml.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

# `uuvbench run` exits 2 when some jobs errored or timed out: those are rows in the table, so the
# report still runs; any other failure stops make.
bench: $(STAMP)
	$(VENV)/bin/uuvbench run --config benchmark/configs/default.toml --out results/default || test $$? -eq 2
	$(VENV)/bin/uuvbench report results/default

test: $(STAMP)
	$(PY) -m pytest -q -n 2 --timeout=600 --hypothesis-profile=ci

# random examples instead of the fixed ones (slower; for looking for counter-examples, not for CI)
test-explore: $(STAMP)
	$(PY) -m pytest -q -n 2 --timeout=600 --hypothesis-profile=explore

lint: $(STAMP)
	$(VENV)/bin/ruff check .

clean-venv:
	rm -rf $(VENV)
