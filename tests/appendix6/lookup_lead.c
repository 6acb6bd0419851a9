/* Test program: the lookup() and lead() routines of the Appendix 6 listing compiled
 * against a generated eft_nonlinear.h with gcc -std=c99 -Wall -Werror.
 *
 * The two routines and lead_coefficients_transferfunction() are taken from the listing in
 * the thesis text at test time (tests/appendix6/listing.py writes them to
 * appendix6_routines.c), with the listing's undefined T read as Tl and the unused
 * "int i;" of lead() left out (it is the only -Wall complaint in these routines).
 *
 * Standard input: N, then N flows (in^3/s) for lookup(); M, then M lead inputs.
 * Standard output: N spool openings, then M lead outputs, one per line (17 digits).
 */
#include <stdio.h>

#include "eft_nonlinear.h"

void lead_coefficients_transferfunction(); /* phase lead network coefficients */
double lead(); /* adjust phase */
double lookup(); /* nonlinear flow property */

#include "appendix6_routines.c"

int main(void)
{
    long n, k;
    Tl = Tl_DEF/(1-ALPHA);
    In_prev = 0.0;
    Out_prev = 0.0;
    if (scanf("%ld", &n) != 1) return 3;
    for (k = 0; k < n; k++) {
        if (scanf("%lf", &flow) != 1) return 4;
        printf("%.17g\n", lookup());
    }
    if (scanf("%ld", &n) != 1) return 5;
    for (k = 0; k < n; k++) {
        if (scanf("%lf", &In_cur) != 1) return 6;
        printf("%.17g\n", lead());
    }
    printf("%d\n", MAXPTS);
    return 0;
}
