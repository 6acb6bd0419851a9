/*
 * eft_compensator.h - portable C99 velocity feedback compensation for Effective Force
 * Testing (Section 6.4 and Appendix 6 of Zhao's dissertation), free of any vendor
 * real-time library.  Written by eftcli (eft export compensator).
 *
 * Call eft_comp_step() once per sample period with the four input voltages; it returns
 * the voltage to send to the servovalve controller (command sum) and keeps its state in
 * an eft_comp_state.  Units: inputs and outputs V; internally in/s, in^2, in^3/s, ksi.
 *
 * Differences from the printed listing (hazards fixed):
 *   - beyond the flow table the required opening is clamped to the end opening or
 *     extrapolated along the end segment, and such samples are counted in
 *     eft_comp_state.saturated (the listing's lookup() returned 0 above the table,
 *     dropping the compensation);
 *   - the lead coefficients are computed once from the lead time T_ld (no undefined T);
 *   - the load-pressure correction is bounded: 1 -+ P_L/P_s is held at 0.01 or above.
 */
#ifndef EFT_COMPENSATOR_H
#define EFT_COMPENSATOR_H

#include <stddef.h>

#define EFT_COMP_MAXPTS 64

#define EFT_MODE_NONE 0      /* no compensation: output = command_gain * command */
#define EFT_MODE_LINEAR 1    /* x_v = Q_c / K_v (Eq. 5.5) */
#define EFT_MODE_NONLINEAR 2 /* load-pressure correction and inverse flow curve (Section 5.5.2) */

#define EFT_BEYOND_CLAMP 0       /* hold the end opening beyond the table */
#define EFT_BEYOND_EXTRAPOLATE 1 /* extend the end segments linearly */

/* Constants of the compensation (set once). */
typedef struct {
    int mode;                    /* EFT_MODE_* */
    int beyond;                  /* EFT_BEYOND_* */
    double level;                /* compensation level, fraction (1 = full) */
    double area;                 /* piston area A, in^2 */
    double p_gain;               /* controller P gain G_p, - */
    double valve_gain;           /* valve gain K_s, 1/V */
    double supply_pressure;      /* supply pressure P_s, ksi */
    double flow_gain;            /* initial flow gain K_v, in^3/s (linear mode) */
    double c_cur, c_in, c_out;   /* phase-lead coefficients, Eq. (6.4) */
    double velocity_sensitivity; /* velocity transducer S_v, V/(in/s) */
    double force_conversion;     /* load conversion C_F, V/kip */
    double spool_full_scale;     /* spool signal at full opening, V */
    double command_gain;         /* factor on the command voltage (1.02 in the thesis) */
    long offset_samples;         /* samples averaged for the initial offsets (0: none) */
    int npts;                    /* points of the flow curve */
    double flow[EFT_COMP_MAXPTS];  /* no-load flow, in^3/s, strictly increasing */
    double spool[EFT_COMP_MAXPTS]; /* spool opening, fraction, strictly increasing */
} eft_comp_params;

/* State of the compensation between samples. */
typedef struct {
    eft_comp_params p;
    long count;          /* samples processed */
    double sum[4];       /* offset accumulators: command, velocity, spool, load (V) */
    double offset[4];    /* initial offsets, V */
    double in_prev;      /* previous lead input (spool opening) */
    double out_prev;     /* previous lead output */
    double compensation; /* last compensation voltage, V */
    long saturated;      /* samples whose required flow lay beyond the table */
} eft_comp_state;

/* Copy and check the constants, reset the state; returns 0, or a negative code for
   invalid constants (-1 mode, -2 flow table, -3 non-positive gain or area). */
int eft_comp_init(eft_comp_state *s, const eft_comp_params *p);

/* Forget offsets, lead history and the saturation count. */
void eft_comp_reset(eft_comp_state *s);

/* One sample: inputs in V (command, velocity, spool, load); returns the output V.
   During the first offset_samples samples the offsets are measured and 0 is returned. */
double eft_comp_step(eft_comp_state *s, double cmd_v, double vel_v, double spool_v, double load_v);

/* eft_comp_step over n samples; out_v and comp_v (may be NULL) receive output and compensation. */
void eft_comp_run(eft_comp_state *s, long n, const double *cmd_v, const double *vel_v,
                  const double *spool_v, const double *load_v, double *out_v, double *comp_v);

size_t eft_comp_state_size(void);
long eft_comp_saturated(const eft_comp_state *s);
double eft_comp_last_compensation(const eft_comp_state *s);

/* The constants exported for this test system (eft_compensator_params.c); returns 0. */
int eft_comp_generated_params(eft_comp_params *p);

/* DSP sample period of the exported constants, s (eft_compensator_params.c). */
extern const double EFT_COMP_SAMPLE_PERIOD;

#endif /* EFT_COMPENSATOR_H */
