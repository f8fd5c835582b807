/* vmath_check.c - pow_unit (runtime/vmath.h) against double-precision pow.
 *
 * For each exponent prints "exponent y E1 E2": the worst relative error over x in
 * (0, 1] (a geometric sweep over the normal floats, a sweep over the denormals' bit
 * patterns, a linear sweep near 1) where the result is >= 1e-3 (E1) and anywhere (E2).
 * Then the special cases, one per line as "name value". */
#include <math.h>
#include <stdio.h>

#include "vmath.h"

static const float EXPONENTS[] = {0.0f, 0.25f, 0.5f, 1.0f, 2.0f, 5.0f, 10.0f, 15.0f, 64.0f, 1000.0f};

/* Relative error, or 0 where pow(x, y) is below `floor` (those results are checked
 * by the looser call with a lower floor). */
static double rel_error(float x, float y, double floor) {
    const double want = pow((double)x, (double)y);
    const double got = pow_unit(x, y);
    if (want < floor)
        return 0.0;
    if (want < 1e-30)  /* far below anything a pixel can show; only require tininess */
        return got < 1e-29 ? 0.0 : 1.0;
    return fabs(got - want) / want;
}

/* Worst relative error for exponent y over results >= floor. */
static double worst_error(float y, double floor) {
    double worst = 0.0;
    for (float x = 1.0f; x > 1e-37f; x *= 0.9993f) {
        const double e = rel_error(x, y, floor);
        worst = e > worst ? e : worst;
    }
    for (uint32_t bits = 1; bits < 0x00800000u; bits += 997) { /* the denormals */
        const double e = rel_error(float_of(bits), y, floor);
        worst = e > worst ? e : worst;
    }
    for (int i = 0; i <= 100000; i++) {
        const double e = rel_error(1.0f - (float)i * 1e-6f, y, floor);
        worst = e > worst ? e : worst;
    }
    return worst;
}

int main(void) {
    for (size_t k = 0; k < sizeof EXPONENTS / sizeof EXPONENTS[0]; k++) {
        const float y = EXPONENTS[k];
        printf("exponent %g %.3g %.3g\n", (double)y, worst_error(y, 1e-3), worst_error(y, 0.0));
    }
    printf("zero_to_zero %g\n", (double)pow_unit(0.0f, 0.0f));
    printf("zero_to_two %g\n", (double)pow_unit(0.0f, 2.0f));
    printf("one_to_1000 %g\n", (double)pow_unit(1.0f, 1000.0f));
    printf("half_to_zero %g\n", (double)pow_unit(0.5f, 0.0f));
    printf("above_one %g\n", (double)pow_unit(1.0000001f, 15.0f));
    printf("select_nan %g\n", (double)select_f(0, NAN, 2.0f));
    return 0;
}
