/*
 * eft_compensator.c - portable C99 velocity feedback compensation (see eft_compensator.h).
 * Written by eftcli (eft export compensator).  Thesis equations: Eq. (5.5), (6.1), (6.4),
 * Sections 5.5.2 and 6.4.
 */
#include <math.h>
#include <string.h>

#include "eft_compensator.h"

static int eft_valid(const eft_comp_params *p)
{
    int i;
    if (p->mode < EFT_MODE_NONE || p->mode > EFT_MODE_NONLINEAR) return -1;
    if (p->beyond != EFT_BEYOND_CLAMP && p->beyond != EFT_BEYOND_EXTRAPOLATE) return -1;
    if (p->npts < 2 || p->npts > EFT_COMP_MAXPTS) return -2;
    for (i = 1; i < p->npts; i++) {
        if (!(p->flow[i] > p->flow[i - 1]) || !(p->spool[i] > p->spool[i - 1])) return -2;
    }
    if (!(p->area > 0.0) || !(p->p_gain > 0.0) || !(p->valve_gain > 0.0) ||
        !(p->supply_pressure > 0.0) || !(p->flow_gain > 0.0) ||
        !(p->velocity_sensitivity > 0.0) || !(p->force_conversion > 0.0) ||
        !(p->spool_full_scale > 0.0) || p->offset_samples < 0) return -3;
    return 0;
}

void eft_comp_reset(eft_comp_state *s)
{
    int i;
    s->count = 0;
    for (i = 0; i < 4; i++) {
        s->sum[i] = 0.0;
        s->offset[i] = 0.0;
    }
    s->in_prev = 0.0;
    s->out_prev = 0.0;
    s->compensation = 0.0;
    s->saturated = 0;
}

int eft_comp_init(eft_comp_state *s, const eft_comp_params *p)
{
    int rc = eft_valid(p);
    if (rc != 0) return rc;
    memcpy(&s->p, p, sizeof(*p));
    eft_comp_reset(s);
    return 0;
}

/* Inverse of the flow curve: opening for flow q; *beyond set when q lies outside the table. */
static double eft_lookup(const eft_comp_params *p, double q, int *beyond)
{
    int n = p->npts, lo = 0, hi = n - 1;
    *beyond = 0;
    if (q < p->flow[0] || q > p->flow[n - 1]) {
        *beyond = 1;
        if (p->beyond == EFT_BEYOND_CLAMP) return q < p->flow[0] ? p->spool[0] : p->spool[n - 1];
        if (q < p->flow[0]) {
            lo = 0;
            hi = 1;
        } else {
            lo = n - 2;
            hi = n - 1;
        }
        return p->spool[lo] + (q - p->flow[lo]) * (p->spool[hi] - p->spool[lo]) / (p->flow[hi] - p->flow[lo]);
    }
    if (q == p->flow[n - 1]) return p->spool[n - 1];
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (p->flow[mid] <= q) lo = mid;
        else hi = mid;
    }
    return p->spool[lo] + (q - p->flow[lo]) * (p->spool[hi] - p->spool[lo]) / (p->flow[hi] - p->flow[lo]);
}

double eft_comp_step(eft_comp_state *s, double cmd_v, double vel_v, double spool_v, double load_v)
{
    const eft_comp_params *p = &s->p;
    double cmd, vel, spo, lpres, q, req, y, r;
    int i, beyond = 0;

    if (s->count < p->offset_samples) { /* find initial offsets (Section 6.4) */
        s->sum[0] += cmd_v;
        s->sum[1] += vel_v;
        s->sum[2] += spool_v;
        s->sum[3] += load_v;
        s->count++;
        if (s->count == p->offset_samples) {
            for (i = 0; i < 4; i++) s->offset[i] = s->sum[i] / (double)p->offset_samples;
        }
        s->compensation = 0.0;
        return 0.0;
    }
    s->count++;
    cmd = cmd_v - s->offset[0];                                      /* V */
    vel = (vel_v - s->offset[1]) / p->velocity_sensitivity;          /* in/s */
    spo = (spool_v - s->offset[2]) / p->spool_full_scale;            /* fraction */
    lpres = (load_v - s->offset[3]) / p->force_conversion / p->area; /* ksi */

    if (p->mode == EFT_MODE_NONE) {
        s->compensation = 0.0;
        return p->command_gain * cmd;
    }
    q = p->level * p->area * vel; /* compensation flow A x', in^3/s */
    if (p->mode == EFT_MODE_LINEAR) {
        req = q / p->flow_gain; /* Eq. (5.5) */
        if (req > 1.0 || req < -1.0) {
            beyond = 1;
            if (p->beyond == EFT_BEYOND_CLAMP) req = req > 0.0 ? 1.0 : -1.0;
        }
    } else {
        r = spo > 0.0 ? 1.0 - lpres / p->supply_pressure : 1.0 + lpres / p->supply_pressure;
        if (r < 0.01) { /* beyond P_s the correction would be unbounded */
            r = 0.01;
            beyond = 1;
        }
        q = q / sqrt(r); /* load-pressure influence, Eq. (6.1) */
        {
            int out_of_table;
            req = eft_lookup(p, q, &out_of_table);
            beyond = beyond || out_of_table;
        }
    }
    if (beyond) s->saturated++;
    y = p->c_cur * req + p->c_in * s->in_prev + p->c_out * s->out_prev; /* Eq. (6.4) */
    s->in_prev = req;
    s->out_prev = y;
    s->compensation = y / (p->valve_gain * p->p_gain); /* 1/(K_s G_p), V */
    return p->command_gain * cmd + s->compensation;
}

void eft_comp_run(eft_comp_state *s, long n, const double *cmd_v, const double *vel_v,
                  const double *spool_v, const double *load_v, double *out_v, double *comp_v)
{
    long k;
    for (k = 0; k < n; k++) {
        double out = eft_comp_step(s, cmd_v[k], vel_v[k], spool_v[k], load_v[k]);
        if (out_v) out_v[k] = out;
        if (comp_v) comp_v[k] = s->compensation;
    }
}

size_t eft_comp_state_size(void) { return sizeof(eft_comp_state); }

long eft_comp_saturated(const eft_comp_state *s) { return s->saturated; }

double eft_comp_last_compensation(const eft_comp_state *s) { return s->compensation; }
