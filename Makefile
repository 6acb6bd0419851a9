# eftcli: the Appendix 3 lab procedure, one make away.
#   make demo                      - the whole chain on the shipped sample data (default pipeline)
#   make demo PIPELINE=one-story   - the same for another campaign in pipelines/
#   make test                      - the test suite
#   make <step>                    - one Appendix 3 step and what it needs (see `make help`)
# Both create the virtual environment .venv when it is missing.

.DEFAULT_GOAL := demo

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
EFT := $(VENV)/bin/eft
STAMP := $(VENV)/.installed

.PHONY: venv test lint format bench fuzz clean help demo sample-data clean-pipeline \
	system valve flow structure gain flow-test commands check header compensator rehearse report

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@# Compile the simulator's numba kernels once so that every later run starts fast.
	-$(PY) -m eftcli.simulate.warmup
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q -n 2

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

help:
	@echo "make demo [PIPELINE=$(PIPELINE)]  the whole chain, ending with $(B)/report.html"
	@echo "steps (Appendix 3), each re-run only when its inputs changed:"
	@echo "  system valve flow structure gain flow-test commands check header compensator rehearse report"
	@echo "make sample-data     regenerate sample_data/ with eft synth (both pipelines)"
	@echo "make fuzz            10,000+ mutated inputs per reader, 200 kill -9 of campaign writers"
	@echo "make clean-pipeline  remove build/$(PIPELINE) only; make clean removes build/"
	@echo "pipelines: $(notdir $(wildcard pipelines/*))"

# -------------------------------------------------------------------------------------
# The pipeline chain.  A pipeline is a directory pipelines/<name>/ with system.toml,
# runs.mk (its lab runs and ground-motion records) and pipeline.mk (step options).
# Every output goes under build/<name>/; every step records into build/<name>/campaign.h5
# (with --store where the command has it, else with `eft store add`).  Each step leaves
# a stamp build/<name>/.stamps/<step> ("ok" or "missing"), so make re-runs only the steps
# downstream of a changed input.  Each stamp also depends on build/<name>/.stamps/<step>.opts,
# the step's eft command line, rewritten only when it changed: a changed option in
# pipeline.mk or runs.mk re-runs that step and what is downstream of it.  A step whose eft command is not available in this
# eftcli, or whose required input was not produced, is recorded as "missing" (the report
# says "not run") and the chain goes on; a failing step (eft check exit 1: a capacity
# limit exceeded) stops the chain before anything downstream is produced.  A "missing"
# step is re-tried when eftcli's commands may have changed (EFT_SOURCES newer than its
# stamp: pyproject.toml or eftcli/cli/*.py, e.g. after a git pull that adds the command).
# -------------------------------------------------------------------------------------
PIPELINE ?= sdof-cart
PIPELINE_DIR ?= pipelines/$(PIPELINE)
BUILD_DIR ?= build/$(PIPELINE)
P := $(PIPELINE_DIR)
B := $(BUILD_DIR)
S := $(B)/.stamps
STORE := $(B)/campaign.h5
SYSTEM := $(P)/system.toml
SD := sample_data/$(PIPELINE)

-include $(P)/pipeline.mk

PIPELINE_GOALS := demo system valve flow structure gain flow-test commands check header \
	compensator rehearse report sample-data-one
ifneq ($(filter $(PIPELINE_GOALS),$(MAKECMDGOALS)),)
ifeq ($(wildcard $(P)/pipeline.mk),)
$(error no pipeline $(P) (pipeline.mk missing); pipelines: $(notdir $(wildcard pipelines/*)))
endif
endif

# Ensure the pipeline exists before running any of its steps.
$(S) $(B)/commands $(B)/rehearse $(B)/compensator: | $(STAMP)
	@test -f $(P)/pipeline.mk || { echo "error: no pipeline $(P) (pipelines: $(notdir $(wildcard pipelines/*)))"; exit 2; }
	@mkdir -p $@

# $(call step,<campaign step>,<eft command>,<arguments>,<store-add arguments>,<required files>)
# Runs `eft <command> <arguments>` when the command exists and every required file is
# there; records the files with `eft store add` when <store-add arguments> is not empty;
# otherwise records the step as missing with the reason.
define step
@need=""; for f in $(5); do test -f "$$f" || need="$$need $$f"; done; \
if ! $(EFT) $(2) --help >/dev/null 2>&1; then \
  echo "[$(1)] eft $(2) is not available in this eftcli: recorded as not run"; \
  $(EFT) store add $(STORE) $(1) --status missing --note "eft $(2) is not available in this eftcli version" >/dev/null && echo missing > $@; \
elif [ -n "$$need" ]; then \
  echo "[$(1)] needs$$need (not produced upstream): recorded as not run"; \
  $(EFT) store add $(STORE) $(1) --status missing --note "needs$$need, which an earlier step did not produce" >/dev/null && echo missing > $@; \
else \
  echo "[$(1)] eft $(2) $(strip $(3))"; \
  $(EFT) $(2) $(3) || exit $$?; \
  $(if $(strip $(4)),$(EFT) store add $(STORE) $(1) $(4) --command "eft $(2) $(strip $(3))" >/dev/null || exit $$?;) \
  echo ok > $@; \
fi
endef

# Units of the values that `eft check` and `eft simulate` write without a campaign file.
CHECK_UNITS := --unit actuator_capacity=kip --unit flow_capacity=in^3/s --unit peak_displacement=in
REHEARSE_UNITS := $(foreach u,rms_tracking_error=kip peak_tracking_error=kip peak_command=kip \
	peak_force=kip natural_frequency=Hz min_ratio_frequency=Hz peak_spool=fraction saturated=samples \
	peak_displacement_expected=in peak_displacement_simulated=in peak_velocity_expected=in/s \
	peak_velocity_simulated=in/s rms_displacement_error=in dt=s,--unit $(u))

# The flow table for the steps after `flow`: the identified one when it exists.
FLOW_OPT = $$(test -f $(B)/flow.csv && echo --flow $(B)/flow.csv)
FLOW_INPUT = $$(test -f $(B)/flow.csv && echo --input $(B)/flow.csv)

demo: report
	@echo "report: $(B)/report.html"

system: $(S)/system
ARGS_system = $(SYSTEM)
$(S)/system: $(SYSTEM) $(S)/system.opts | $(S)
	@echo "[system] $(SYSTEM)"
	@$(EFT) store add $(STORE) system $(SYSTEM) --input $(SYSTEM) >/dev/null
	@echo ok > $@

valve: $(S)/valve
ARGS_valve = $(VALVE_RUN) $(VALVE_OPTS) --out $(B)/valve.json --plot $(B)/valve.png --store $(STORE) --force
$(S)/valve: $(VALVE_RUN) $(S)/valve.opts | $(S)
	$(call step,identify/valve,identify valve,$(ARGS_valve))

flow: $(S)/flow
ARGS_flow = $(FLOW_RUNS) $(FLOW_OPTS) --out $(B)/flow.csv --plot $(B)/flow.png --store $(STORE) --force
$(S)/flow: $(FLOW_RUNS) $(SYSTEM) $(S)/flow.opts | $(S)
	$(call step,identify/flow,identify flow,$(ARGS_flow))

structure: $(S)/stiffness $(S)/damping
ARGS_stiffness = $(STATIC_RUN) $(STIFFNESS_OPTS) --out $(B)/stiffness.json --plot $(B)/stiffness.png --store $(STORE) --force
$(S)/stiffness: $(STATIC_RUN) $(S)/stiffness.opts | $(S)
	$(call step,identify/stiffness,identify stiffness,$(ARGS_stiffness))

# The damping fit takes the stiffness just identified (Section 4.4: k from the static test).
ARGS_damping = $(FREEVIB_RUN) $(DAMPING_OPTS) --stiffness-from $(B)/stiffness.json --out $(B)/damping.json --plot $(B)/damping.png --store $(STORE) --force
$(S)/damping: $(FREEVIB_RUN) $(S)/stiffness $(SYSTEM) $(S)/damping.opts | $(S)
	$(call step,identify/damping,identify damping,$(ARGS_damping),,$(B)/stiffness.json)

gain: $(S)/gain
ARGS_gain = --config $(SYSTEM) $(GAIN_OPTS) --out $(B)/gain.json --plot $(B)/gain.png --store $(STORE) --force
$(S)/gain: $(SYSTEM) $(S)/gain.opts | $(S)
	$(call step,design/gain,design gain,$(ARGS_gain))

flow-test: $(S)/flow-test
ARGS_flow-test = --config $(SYSTEM) $(FLOWTEST_OPTS) --out $(B)/flow_test.json --store $(STORE) --force
$(S)/flow-test: $(SYSTEM) $(S)/flow-test.opts | $(S)
	$(call step,design/flow-test,design flow-test,$(ARGS_flow-test))

# Commands: one rule set per entry of COMMANDS (runs.mk): CMD_<name> is the eft
# command line (make-command or make-sweep) and CMD_<name>_INPUTS the files it reads.
define COMMAND_RULES
ARGS_command-$(1) = $$(CMD_$(1)) --out $(B)/commands/$(1).txt --plot $(B)/commands/$(1).png --force
$(S)/command-$(1): $$(CMD_$(1)_INPUTS) $(S)/command-$(1).opts | $(S) $(B)/commands
	$$(call step,commands/$(1),$$(word 1,$$(CMD_$(1))),$$(wordlist 2,99,$$(CMD_$(1))) --out $(B)/commands/$(1).txt --plot $(B)/commands/$(1).png --force,$(B)/commands/$(1).txt $$(addprefix --input ,$$(CMD_$(1)_INPUTS)))

# "Match Test and Equipment Capacity": exit 1 (a limit exceeded) stops the chain here.
ARGS_check-$(1) = $(B)/commands/$(1).txt --config $(SYSTEM) $$(FLOW_OPT) $$(CHECK_OPTS) --out $(B)/check-$(1).json --force
$(S)/check-$(1): $(S)/command-$(1) $(S)/flow $(SYSTEM) $(S)/check-$(1).opts | $(S)
	@if ! $(EFT) check --help >/dev/null 2>&1 || [ ! -f $(B)/commands/$(1).txt ]; then \
	  echo "[check/$(1)] eft check or the command file is not available: recorded as not run"; \
	  $(EFT) store add $(STORE) check/$(1) --status missing --note "eft check or commands/$(1).txt not available" >/dev/null && echo missing > $$@; \
	else \
	  echo "[check/$(1)] eft check $(B)/commands/$(1).txt --config $(SYSTEM) $$(FLOW_OPT) $$(CHECK_OPTS)"; \
	  $(EFT) check $(B)/commands/$(1).txt --config $(SYSTEM) $$(FLOW_OPT) $$(CHECK_OPTS) --out $(B)/check-$(1).json --force > $(B)/check-$(1).txt; rc=$$$$?; \
	  cat $(B)/check-$(1).txt; \
	  if [ $$$$rc -eq 0 ]; then st=ok; elif [ $$$$rc -eq 1 ]; then st=failed; else exit $$$$rc; fi; \
	  files="$(B)/check-$(1).txt"; test -f $(B)/check-$(1).json && files="$$$$files $(B)/check-$(1).json"; \
	  $(EFT) store add $(STORE) check/$(1) $$$$files --status $$$$st $(CHECK_UNITS) --input $(B)/commands/$(1).txt --input $(SYSTEM) \
	    $$$$(test -f $(B)/flow.csv && echo --input $(B)/flow.csv) --command "eft check $(B)/commands/$(1).txt --config $(SYSTEM) $$(FLOW_OPT) $$(CHECK_OPTS)" >/dev/null || exit $$$$?; \
	  if [ $$$$st = failed ]; then \
	    rm -f $(S)/rehearse-$(1) $(B)/rehearse/$(1).h5 $(B)/rehearse/$(1).png $(S)/report $(B)/report.html; \
	    echo "[check/$(1)] a capacity limit is exceeded: the chain stops here (see $(B)/check-$(1).txt); earlier rehearsal and report outputs removed"; exit 1; fi; \
	  echo ok > $$@; \
	fi

# Rehearse the test on the simulated system with the nonlinear compensation (Section 6.4).
ARGS_rehearse-$(1) = $(B)/commands/$(1).txt --config $(SYSTEM) $$(FLOW_OPT) $$(REHEARSE_OPTS) --out $(B)/rehearse/$(1).h5 --plot $(B)/rehearse/$(1).png --force
$(S)/rehearse-$(1): $(S)/check-$(1) $(S)/flow $(SYSTEM) $(S)/rehearse-$(1).opts | $(S) $(B)/rehearse
	$$(call step,rehearse/$(1),simulate,$$(ARGS_rehearse-$(1)),$(B)/rehearse/$(1).h5 --max-rows 20000 $(REHEARSE_UNITS) --input $(B)/commands/$(1).txt --input $(SYSTEM) $$(FLOW_INPUT),$(B)/commands/$(1).txt)
endef
$(foreach c,$(COMMANDS),$(eval $(call COMMAND_RULES,$(c))))

commands: $(COMMANDS:%=$(S)/command-%)
check: $(COMMANDS:%=$(S)/check-%)

header: $(S)/header
ARGS_header = $(B)/flow.csv --config $(SYSTEM) --out $(B)/eft_nonlinear.h --force
$(S)/header: $(S)/flow $(SYSTEM) $(COMMANDS:%=$(S)/check-%) $(S)/header.opts | $(S)
	$(call step,export/header,export header,$(ARGS_header),$(B)/eft_nonlinear.h --input $(B)/flow.csv --input $(SYSTEM),$(B)/flow.csv)

compensator: $(S)/compensation $(S)/compensator
ARGS_compensation = --config $(SYSTEM) --out $(B)/compensation.json --store $(STORE) --force
$(S)/compensation: $(SYSTEM) $(COMMANDS:%=$(S)/check-%) $(S)/compensation.opts | $(S)
	$(call step,design/compensation,design compensation,$(ARGS_compensation))
ARGS_compensator = --config $(SYSTEM) --flow $(B)/flow.csv --out-dir $(B)/compensator --force
$(S)/compensator: $(S)/flow $(SYSTEM) $(COMMANDS:%=$(S)/check-%) $(S)/compensator.opts | $(S) $(B)/compensator
	$(call step,export/compensator,export compensator,$(ARGS_compensator),$$(ls $(B)/compensator/* 2>/dev/null) --input $(B)/flow.csv --input $(SYSTEM),$(B)/flow.csv)

rehearse: $(COMMANDS:%=$(S)/rehearse-%)

STEP_STAMPS = $(S)/system $(S)/valve $(S)/flow $(S)/stiffness $(S)/damping $(S)/gain \
	$(S)/flow-test $(S)/header $(S)/compensation $(S)/compensator \
	$(COMMANDS:%=$(S)/command-%) $(COMMANDS:%=$(S)/check-%) $(COMMANDS:%=$(S)/rehearse-%)

# The option files: $(S)/<stamp>.opts holds the step's command line and is rewritten (when
# make reads this file, before it compares dates) only when that line changed.
same = $(and $(findstring x$(1)x,x$(2)x),$(findstring x$(2)x,x$(1)x))
track = $(if $(call same,$(strip $(file <$(S)/$(1).opts)),$(strip $(2))),,$(file >$(S)/$(1).opts,$(strip $(2))))
NON_PIPELINE_GOALS := venv test lint format bench fuzz clean help clean-pipeline sample-data
ifneq ($(filter-out $(NON_PIPELINE_GOALS),$(or $(MAKECMDGOALS),$(.DEFAULT_GOAL))),)
ifneq ($(wildcard $(P)/pipeline.mk),)
$(shell mkdir -p $(S))
$(foreach s,$(patsubst $(S)/%,%,$(STEP_STAMPS)),$(call track,$(s),$(ARGS_$(s))))
endif
endif
$(S)/%.opts: ;

# A step recorded as "missing" is re-tried when eftcli's command set may have changed.
EFT_SOURCES ?= pyproject.toml $(wildcard eftcli/cli/*.py)
MISSING_STAMPS := $(foreach f,$(filter-out %.opts,$(wildcard $(S)/*)),$(if $(filter missing,$(file <$(f))),$(f)))
$(MISSING_STAMPS): $(EFT_SOURCES)

# The report is rebuilt when a step changed, and when eftcli's report code changed.
REPORT_SOURCES ?= $(wildcard eftcli/report*.py eftcli/plots/report.py)
report: $(B)/report.html
$(B)/report.html: $(STEP_STAMPS) $(REPORT_SOURCES) | $(S)
	@echo "[report] eft report $(STORE) --out $@"
	@$(EFT) report $(STORE) --out $@ --force

clean-pipeline:
	rm -rf $(B)

# -------------------------------------------------------------------------------------
# Sample data: the synthetic lab runs of both pipelines, made by our simulator with a
# known truth (`eft synth`, each run with a .truth.json beside it), plus the record.
# -------------------------------------------------------------------------------------
SAMPLE_PIPELINES := sdof-cart one-story

sample-data: | $(STAMP)
	$(PY) sample_data/make_synthetic_record.py --force
	@for p in $(SAMPLE_PIPELINES); do $(MAKE) --no-print-directory sample-data-one PIPELINE=$$p || exit $$?; done

.PHONY: sample-data-one
sample-data-one: | $(STAMP)
	@mkdir -p $(SD)
	$(EFT) synth valve-sweep --config $(SYSTEM) $(SYNTH_VALVE_OPTS) --out $(VALVE_RUN) --force
	@set -e; for a in $(FLOW_AMPLITUDES); do \
	  echo "$(EFT) synth flow-run --config $(SYSTEM) --amplitude $$a $(SYNTH_FLOW_OPTS) --out $(SD)/flow_$${a}in.csv --force"; \
	  $(EFT) synth flow-run --config $(SYSTEM) --amplitude $$a $(SYNTH_FLOW_OPTS) --out $(SD)/flow_$${a}in.csv --force; done
	$(EFT) synth free-vibration --config $(SYSTEM) $(SYNTH_FREEVIB_OPTS) --out $(FREEVIB_RUN) --force
	$(EFT) synth static-load --config $(SYSTEM) $(SYNTH_STATIC_OPTS) --out $(STATIC_RUN) --force
