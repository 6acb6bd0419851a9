# The lab runs and ground-motion records of the sdof-cart campaign (the mass-spring-damper
# cart of Chapters 4-6, Table 4.1).  Paths are relative to the repository root; the runs
# are synthetic (made by `make sample-data` with eft synth; each has a .truth.json beside it).

# Identify Servovalve Dynamics (Section 4.2.1): blocked actuator, valve-command sinesweep.
VALVE_RUN := $(SD)/valve_sweep.csv
# Identify Servovalve Flow Property (Table A3.1): actuator in air, displacement control,
# one run per command amplitude, in.
FLOW_AMPLITUDES := 1 2 3 4 4.5
FLOW_RUNS := $(foreach a,$(FLOW_AMPLITUDES),$(SD)/flow_$(a)in.csv)
# Identify Structural Properties (Section 4.4): static loading test and free vibration.
STATIC_RUN := $(SD)/static_load.csv
FREEVIB_RUN := $(SD)/free_vibration.csv

# Commands (Section 6.1.2): the synthetic record at 0.2 g, and the 2-kip 0-10 Hz sweep
# of the Chapter 5-6 tests.  CMD_<name> = eft command and options; _INPUTS = files read.
COMMANDS := record sweep
CMD_record := make-command sample_data/synthetic_record.at2 --config $(SYSTEM) --pga 0.2 --start 1 --end 21
CMD_record_INPUTS := sample_data/synthetic_record.at2 $(SYSTEM)
CMD_sweep := make-sweep --amplitude 2.0 --f-max 10 --duration 32 --dt 0.002
CMD_sweep_INPUTS :=
