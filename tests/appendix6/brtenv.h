/* Test stub of the dSPACE real-time header brtenv.h used by eft_nonlinear.c (Appendix 6).
 *
 * Instead of a sampling-clock interrupt, RTLIB_SRT_START(dt, isr) reads the ADC samples
 * from standard input (first N, then N lines "adc1 adc2 adc3 adc4", normalized -1..1),
 * calls the service routine once per sample, prints every value written to DAC1 (one per
 * line, 17 digits) and exits.  Everything else does nothing.
 */
#ifndef BRTENV_STUB_H
#define BRTENV_STUB_H

#include <stdio.h>
#include <stdlib.h>

#define MSG_SM_RTLIB 0
#define DS1102_NO_ERROR 0

static double brt_adc[5];

static inline void init(void) {}
static inline void msg_info_set(int module, int number, const char *text)
{
    (void)module;
    (void)number;
    (void)text;
}
static inline int msg_last_error_number(void) { return DS1102_NO_ERROR; }
static inline void host_service(int a, int b)
{
    (void)a;
    (void)b;
}
static inline void ds1102_ad_start(void) {}
static inline double ds1102_ad(int channel) { return brt_adc[channel]; }
static inline void ds1102_da(int channel, double value)
{
    if (channel == 1) printf("%.17g\n", value);
}

static inline void brt_run(void (*isr)(void))
{
    long n, k;
    if (scanf("%ld", &n) != 1) exit(3);
    for (k = 0; k < n; k++) {
        if (scanf("%lf %lf %lf %lf", &brt_adc[1], &brt_adc[2], &brt_adc[3], &brt_adc[4]) != 4) exit(4);
        isr();
    }
    exit(0);
}

#define RTLIB_TIC_INIT() ((void)0)
#define RTLIB_TIC_START() ((void)0)
#define RTLIB_TIC_READ() 0.0
#define RTLIB_SRT_START(dt, isr) brt_run(isr)
#define RTLIB_SRT_ISR_BEGIN() ((void)0)
#define RTLIB_SRT_ISR_END() ((void)0)
#define RTLIB_SRT_DISABLE() ((void)0)
#define RTLIB_SRT_ENABLE() ((void)0)
#define RTLIB_BACKGROUND_SERVICE() ((void)0)

#endif
