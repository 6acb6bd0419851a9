# Makefile fragment of the sdof-cart campaign, included by the root Makefile with
# PIPELINE=sdof-cart (the default).  Step options only; the runs are listed in runs.mk.
include $(P)/runs.mk

# Valve: fit the equivalent second-order model Eq. (A3.4) up to 50 Hz.
VALVE_OPTS := --input valve_command --output spool --f-max 50
# Flow: piston area A = 12.73 in^2 (Table 4.1); flow = A x velocity (Appendix 3).  The runs
# are sampled at 1000 Hz, so the displacement is low-pass filtered (zero phase) at 80 Hz,
# about 20x the 3-5 Hz run frequency, before differencing.
FLOW_OPTS := --area 12.73 --cutoff 80
# Structure: the cart's precompressed springs give a bilinear static curve (Section 4.4);
# the free-vibration fit takes k, k_2 and the precompression from the static test, starts
# from the weighed 15.5 kip (Table 4.1) and fits the mass too (as Section 8.2 does), so a
# small stiffness error of the static test does not bias the damping and friction.
STIFFNESS_OPTS := --bilinear
DAMPING_OPTS := --weight 15.5 --fit-mass
# Design: Fig. 7.2's leakage sweep; the flow-test plan of Appendix 3 (secant through
# 600 in^3/s, target openings as in Table A3.1).
GAIN_OPTS := --leakage-range 0:12
FLOWTEST_OPTS := --secant-flow 600 --openings 0.2,0.4,0.6,0.8,0.9
CHECK_OPTS :=
REHEARSE_OPTS := --compensation nonlinear

# Sample data (make sample-data): small files; valve sweep at 500 Hz (0-100 Hz in 100 s).
SYNTH_VALVE_OPTS := --amplitude 2.0 --f-max 100 --duration 100 --rate 500 --noise 0.01 --seed 1
SYNTH_FLOW_OPTS := --flow sample_data/sdof-cart/table_4_2_flow.csv --rate 1000 --cycles 8 --noise 0.002 --seed 2
SYNTH_FREEVIB_OPTS := --offset -0.69 --duration 20 --rate 200 --noise 0.002 --seed 3
SYNTH_STATIC_OPTS := --max-displacement 3.0 --noise 0.01 --seed 4
