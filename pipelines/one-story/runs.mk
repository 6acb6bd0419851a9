# The lab runs and ground-motion records of the one-story campaign (the steel frame of
# Chapter 8 with both fluid dampers).  Paths are relative to the repository root; the runs
# are synthetic (made by `make sample-data` with eft synth; each has a .truth.json beside it).

# Identify Servovalve Dynamics: blocked actuator, valve-command sinesweep (shorter than the
# cart's to keep sample_data small; the same servovalve as Chapters 4-6).
VALVE_RUN := $(SD)/valve_sweep.csv
# Identify Servovalve Flow Property: the command amplitudes of Table 8.2, in.
FLOW_AMPLITUDES := 1 1.5 2 2.5 3 3.5 4 4.5
FLOW_RUNS := $(foreach a,$(FLOW_AMPLITUDES),$(SD)/flow_$(a)in.csv)
# Identify Structural Properties (Sections 8.2-8.3): static loading test (1/4 in offset in
# the thesis; larger here to see the slope well) and free vibration with the dampers.
STATIC_RUN := $(SD)/static_load.csv
FREEVIB_RUN := $(SD)/free_vibration.csv

# Commands (Section 8.5): the synthetic record at 0.29 g (the El Centro level of
# Section 8.5.1) and the 2-kip sinesweep of Section 8.5.3 (Fig. 8.28), 0-10 Hz.
COMMANDS := record sweep
CMD_record := make-command sample_data/synthetic_record.at2 --config $(SYSTEM) --pga 0.29 --start 1 --end 21
CMD_record_INPUTS := sample_data/synthetic_record.at2 $(SYSTEM)
CMD_sweep := make-sweep --amplitude 2.0 --f-max 10 --duration 32 --dt 0.002
CMD_sweep_INPUTS :=
