# Makefile fragment of the one-story campaign (Chapter 8), included by the root Makefile
# with PIPELINE=one-story.  Step options only; the runs are listed in runs.mk.
include $(P)/runs.mk

VALVE_OPTS := --input valve_command --output spool --f-max 50
# 1000 Hz runs: zero-phase low-pass at 80 Hz before differencing (as for sdof-cart).
FLOW_OPTS := --area 12.73 --cutoff 80
# The frame is linear up to yield: a linear fit of the static test (Fig. 8.13).
STIFFNESS_OPTS :=
# Section 8.2: the mass is fitted with the damping (--fit-mass), starting from W = 9.61 kip.
DAMPING_OPTS := --weight 9.61 --fit-mass
GAIN_OPTS := --leakage-range 0:12
FLOWTEST_OPTS := --secant-flow 600 --openings 0.2,0.4,0.6,0.8,0.9
CHECK_OPTS :=
REHEARSE_OPTS := --compensation nonlinear

# Sample data (make sample-data): the plant's flow curve is Table 8.2's average.
SYNTH_VALVE_OPTS := --amplitude 2.0 --f-max 100 --duration 50 --rate 500 --noise 0.01 --seed 11
SYNTH_FLOW_OPTS := --flow sample_data/one-story/table_8_2_flow.csv --rate 1000 --cycles 8 --noise 0.002 --seed 12
SYNTH_FREEVIB_OPTS := --offset 0.5 --duration 10 --rate 200 --noise 0.002 --seed 13
SYNTH_STATIC_OPTS := --max-displacement 0.5 --noise 0.005 --seed 14
