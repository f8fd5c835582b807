/* vmath.h - branch-free float math for the per-ray loops: selects, log2, exp2, pow.
 *
 * Everything here is always inlined and written without branches or libm calls, so a
 * loop that uses it still vectorizes under gcc -O3 -mavx2 with the default
 * -ftrapping-math (glibc's vector powf needs -ffast-math; floorf and a ternary over a
 * float operation each keep a loop scalar). Accuracy: pow_unit is within ~1e-6 relative
 * of powf, which tests/runtime/test_runtime_vmath.py checks.
 */
#ifndef SDFC_VMATH_H
#define SDFC_VMATH_H

#include <float.h>
#include <stdint.h>
#include <string.h>

#define INLINE static inline __attribute__((always_inline))

INLINE uint32_t bits_of(float x) {
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

INLINE float float_of(uint32_t u) {
    float x;
    memcpy(&x, &u, sizeof x);
    return x;
}

/* c ? a : b, on the bits. gcc sinks a float operation used by one arm of a ternary into
 * that arm, and then, as it may trap (-ftrapping-math), refuses to if-convert the loop:
 * this form keeps per-ray loops branch-free and so vectorized. Both sides are computed;
 * a NaN on the side not taken never leaks. */
INLINE float select_f(int c, float a, float b) {
    const uint32_t m = 0u - (uint32_t)(c != 0);
    return float_of((bits_of(a) & m) | (bits_of(b) & ~m));
}

/* x, or FLT_MAX where x is +inf or above it: light sums stay finite, so a later product
 * with 0 (kd 0, a black colour channel, a zero weight) is 0 and never inf x 0 = NaN. Any
 * finite x and a NaN (the side of a select_f not taken) pass through unchanged. */
INLINE float cap_f(float x) {
    /* The form of x86's minss (FLT_MAX, x): the first operand where FLT_MAX < x, else x
     * (a NaN compares false, so it is x): one instruction, not select_f's four. */
    return 3.4028234663852886e38f < x ? 3.4028234663852886e38f : x;
}

/* log2(x) for finite x > 0, denormals included; absolute error below 1e-7. Written with
 * selects only, so it vectorizes (glibc's vector powf needs -ffast-math). */
INLINE float log2_pos(float x) {
    const int tiny = x < FLT_MIN;
    const float scaled = x * 8388608.0f; /* 2^23 */
    x = select_f(tiny, scaled, x);
    const uint32_t u = bits_of(x);
    int32_t e = (int32_t)(u >> 23) - 127 - (tiny ? 23 : 0);
    float m = float_of((u & 0x007fffffu) | 0x3f800000u); /* [1, 2) */
    const int high = m > 1.41421356f;
    const float half = m * 0.5f;
    m = select_f(high, half, m);
    e = high ? e + 1 : e;
    /* ln(m) = 2 atanh(s), s = (m - 1) / (m + 1), |s| < 0.172: the series to s^7 is
     * exact to 1e-10. m - 1 is exact (Sterbenz). */
    const float f = m - 1.0f;
    const float s = f / (2.0f + f);
    const float s2 = s * s;
    const float ln = 2.0f * s * (1.0f + s2 * (1.0f / 3.0f + s2 * (0.2f + s2 * (1.0f / 7.0f))));
    return (float)e + ln * 1.44269504f;
}

/* 2^z, z clamped to [-150, 127]; relative error about 1e-7. */
INLINE float exp2_clamped(float z) {
    z = select_f(z < -150.0f, -150.0f, z);
    z = select_f(z > 127.0f, 127.0f, z);
    /* Nearest integer by truncation: floorf does not vectorize under -ftrapping-math. */
    const int32_t ki = (int32_t)(z + select_f(z < 0.0f, -0.5f, 0.5f));
    const float k = (float)ki;
    const float g = (z - k) * 0.693147181f; /* |g| <= ln2 / 2: Taylor to g^7, 5e-9 */
    const float p = 1.0f + g * (1.0f + g * (0.5f + g * (1.0f / 6.0f + g * (1.0f / 24.0f +
                    g * (1.0f / 120.0f + g * (1.0f / 720.0f + g * (1.0f / 5040.0f)))))));
    /* 2^k in two normal factors, so results down in the denormals round once. */
    const int32_t k1 = ki >> 1, k2 = ki - k1;
    return p * float_of((uint32_t)(k1 + 127) << 23) * float_of((uint32_t)(k2 + 127) << 23);
}

/* x^y for x in [0, 1] (slightly above is fine) and y >= 0, with powf's 0^0 = 1. */
INLINE float pow_unit(float x, float y) {
    const float r = exp2_clamped(y * log2_pos(select_f(x > 0.0f, x, 1.0f)));
    return select_f(y == 0.0f, 1.0f, select_f(x > 0.0f, r, 0.0f));
}

#endif
