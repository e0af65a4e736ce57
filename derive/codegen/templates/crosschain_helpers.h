/* The hand-written C helpers of the generated C (crosschain_feedback.c, crosschain_digital.c): what
 * derive/codegen/c_printer.py prints calls to. Inline, C99 library only. */
#ifndef CROSSCHAIN_HELPERS_H
#define CROSSCHAIN_HELPERS_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#ifndef M_PI_2
#define M_PI_2 1.57079632679489661923
#endif

/* C99 fmin / fmax (a NaN operand yields the other), inline: gcc calls the library for fmin, fmax */
static inline double crosschain_fmin(double a, double b) { return (a < b || b != b) ? a : b; }
static inline double crosschain_fmax(double a, double b) { return (a > b || b != b) ? a : b; }

/* cos(acos(a) / 3) for a in [-1/2, 1] (Lemma 1's cubic keeps a in [-0.45, 1]) as the root of
 * T3(c) = 4 c^3 - 3 c = a: a cubic first guess (error < 6e-4) and two Halley steps (cubic
 * convergence): < 0.9 ulp, where acos then cos cost ~19 ns and err by 1.1 ulp; other a: the library. */
static inline double crosschain_cos_acos3(double a) {
    double c, f, d;
    int k;
    if (!(a >= -0.5 && a <= 1.0)) return cos(acos(a) / 3);
    c = 0.8662 + a * (0.1687 + a * (-0.0523 + a * 0.0177));
    for (k = 0; k < 2; ++k) {
        f = (4 * c * c - 3) * c - a;
        d = 12 * c * c - 3;
        c -= 2 * f * d / (2 * d * d - 24 * c * f);
    }
    return c;
}

/* The real cube root, ~8 ns where glibc's cbrt costs ~15 ns (frexp, scalbn) and errs by up to 3 ulp:
 * a first guess from the exponent bits (5 bits), two Halley steps (45 bits), t
 * rounded to 23 bits so that t*t is exact, and one Newton step in the form of Kahan's cbrt (FreeBSD
 * msun s_cbrt.c): error < 0.67 ulp. 0, subnormals, inf and nan go to the library. */
static inline double crosschain_cbrt(double x) {
    const double a = fabs(x);
    uint64_t i;
    double t, t3, s, r;
    if (!(a >= 0x1p-1000 && a <= 0x1p1000)) return cbrt(x);
    memcpy(&i, &a, sizeof i);
    i = i / 3 + 0x2a9f789300000000ULL;
    memcpy(&t, &i, sizeof t);
    t3 = t * t * t;
    t = t * ((t3 + 2 * a) / (2 * t3 + a));
    t3 = t * t * t;
    t = t * ((t3 + 2 * a) / (2 * t3 + a));
    memcpy(&i, &t, sizeof i);
    i = (i + 0x80000000ULL) & 0xffffffffc0000000ULL;
    memcpy(&t, &i, sizeof t);
    s = t * t;
    r = a / s;
    r = (r - t) / (t + t + r);
    t = t + t * r;
    return copysign(t, x);
}

#endif
