/* sin and cos inline, without libm (benchmarks/split.py's bound on what a build can still buy): x reduced
   by k pi/2 (k the nearest integer to 2x/pi; pi/2 in two parts, the first of 33 bits so that k times it is
   exact for |k| < 2^20), then the Taylor series on |r| <= pi/4 (the first term left out is below 1e-16
   there) and the quadrant k mod 4: within 2e-16 of libm for |x| < 200 (without -ffast-math, which may
   reassociate the reduction: 8e-15). Included before a generated file (gcc -include): its sin and cos
   become these. */
#include <math.h>

static inline double inline_trig_quadrant(double x, double *s, double *c) {
#ifdef __SSE4_1__
    double k = nearbyint(x * 0.63661977236758134308);    /* one instruction (roundsd) */
#else
    double k = (x * 0.63661977236758134308 + 6755399441055744.0) - 6755399441055744.0;   /* 1.5 2^52: round to int */
#endif
    double r = (x - k * 1.57079632673412561417) - k * 6.07710050650619224932e-11, r2 = r * r;   /* k pi/2 exact */
    *s = r + r * r2 * (-1.0 / 6 + r2 * (1.0 / 120 + r2 * (-1.0 / 5040 + r2 * (1.0 / 362880 + r2 * (-1.0 / 39916800
         + r2 * (1.0 / 6227020800 + r2 * (-1.0 / 1307674368000)))))));
    *c = 1 + r2 * (-0.5 + r2 * (1.0 / 24 + r2 * (-1.0 / 720 + r2 * (1.0 / 40320 + r2 * (-1.0 / 3628800
         + r2 * (1.0 / 479001600 + r2 * (-1.0 / 87178291200 + r2 * (1.0 / 20922789888000))))))));
    return k;
}

static inline double inline_trig_sin(double x) {
    double s, c;
    long q = (long)inline_trig_quadrant(x, &s, &c) & 3;
    double v = (q & 1) ? c : s;
    return (q & 2) ? -v : v;
}

static inline double inline_trig_cos(double x) {
    double s, c;
    long q = ((long)inline_trig_quadrant(x, &s, &c) + 1) & 3;
    double v = (q & 1) ? c : s;
    return (q & 2) ? -v : v;
}

#define sin inline_trig_sin
#define cos inline_trig_cos
