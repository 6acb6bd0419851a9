# eftcli: the Appendix 3 lab procedure, one make away.
#   make demo   - the whole chain on the shipped sample data (default pipeline)
#   make test   - the test suite
# Both create the virtual environment .venv when it is missing.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
EFT := $(VENV)/bin/eft
STAMP := $(VENV)/.installed

.PHONY: venv test lint format bench clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q -n 2

lint: $(STAMP)
	$(VENV)/bin/ruff check eftcli tests benchmarks
	$(VENV)/bin/ruff format --check eftcli tests benchmarks

format: $(STAMP)
	$(VENV)/bin/ruff format eftcli tests benchmarks
	$(VENV)/bin/ruff check --fix eftcli tests benchmarks

bench: $(STAMP)
	$(PY) benchmarks/run_all.py

clean:
	rm -rf build .pytest_cache
