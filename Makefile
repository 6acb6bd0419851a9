# eftcli: the Appendix 3 lab procedure, one make away.
#   make demo                      - the whole chain on the shipped sample data (default pipeline)
#   make demo PIPELINE=one-story   - the same for another campaign in pipelines/
#   make test                      - the test suite
#   make <step>                    - one Appendix 3 step and what it needs (see `make help`)
# Both create the virtual environment .venv when it is missing.
#
# A pipeline is pipelines/<name>/pipeline.toml (its system file, lab runs, commands and each
# step's options); `eft run <name> [STEP ...]` runs the steps that are out of date against
# the campaign file build/<name>/campaign.h5 and records them.  The steps, their order and
# what "up to date" means live in Python (eftcli.pipeline), where they are tested.

.DEFAULT_GOAL := demo

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
EFT := $(VENV)/bin/eft
STAMP := $(VENV)/.installed
PIPELINE ?= sdof-cart

STEPS := system valve flow structure gain flow-test commands check header compensator rehearse test-import evaluate diagnose report
.PHONY: venv test lint format bench fuzz clean clean-pipeline help demo sample-data $(STEPS)

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@# Byte-compile eftcli: where .pyc files cannot be written at run time, every start
	@# would otherwise compile the modules it imports.
	$(PY) -m compileall -q eftcli
	@# Compile the simulator's numba kernels once so that every later run starts fast.
	-$(PY) -m eftcli.simulate.warmup
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q -n 2 --dist loadgroup

lint: $(STAMP)
	$(VENV)/bin/ruff check eftcli tests benchmarks fuzz
	$(VENV)/bin/ruff format --check eftcli tests benchmarks fuzz

format: $(STAMP)
	$(VENV)/bin/ruff format eftcli tests benchmarks fuzz
	$(VENV)/bin/ruff check --fix eftcli tests benchmarks fuzz

bench: $(STAMP)
	$(PY) benchmarks/run_all.py

# 10,000+ mutated inputs per reader and 200 kill -9 of campaign writers (fuzz/run.py).
fuzz: $(STAMP)
	$(PY) -m fuzz.run

clean:
	rm -rf build .pytest_cache

clean-pipeline:
	rm -rf build/$(PIPELINE)

help: $(STAMP)
	@echo "make demo [PIPELINE=$(PIPELINE)]  every step below, ending with build/$(PIPELINE)/report.html"
	@echo "make <step> [PIPELINE=...]      one step and what it needs, each re-run only when out of date:"
	@$(EFT) run --list
	@echo "make sample-data  regenerate sample_data/ with eft synth; make clean-pipeline removes build/$(PIPELINE)"
	@echo "make fuzz  10,000+ mutated inputs per reader, 200 kill -9 of campaign writers"

# The whole chain, and one target per Appendix 3 step (eft run runs what the step needs).
demo: $(STAMP)
	$(EFT) run $(PIPELINE)

system: $(STAMP)
	$(EFT) run $(PIPELINE) system

valve: $(STAMP)
	$(EFT) run $(PIPELINE) valve

flow: $(STAMP)
	$(EFT) run $(PIPELINE) flow

structure: $(STAMP)
	$(EFT) run $(PIPELINE) structure

gain: $(STAMP)
	$(EFT) run $(PIPELINE) gain

flow-test: $(STAMP)
	$(EFT) run $(PIPELINE) flow-test

commands: $(STAMP)
	$(EFT) run $(PIPELINE) commands

check: $(STAMP)
	$(EFT) run $(PIPELINE) check

header: $(STAMP)
	$(EFT) run $(PIPELINE) header

compensator: $(STAMP)
	$(EFT) run $(PIPELINE) compensator

rehearse: $(STAMP)
	$(EFT) run $(PIPELINE) rehearse

test-import: $(STAMP)
	$(EFT) run $(PIPELINE) test-import

evaluate: $(STAMP)
	$(EFT) run $(PIPELINE) evaluate

diagnose: $(STAMP)
	$(EFT) run $(PIPELINE) diagnose

report: $(STAMP)
	$(EFT) run $(PIPELINE) report

# Sample data: the synthetic record, and the lab runs of both pipelines made by our simulator
# with a known truth ([synth] of each pipeline.toml; each run with a .truth.json beside it).
sample-data: $(STAMP)
	$(PY) sample_data/make_synthetic_record.py --force
	$(EFT) run sdof-cart --sample-data
	$(EFT) run one-story --sample-data
