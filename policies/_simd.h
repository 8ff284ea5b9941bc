/* Small vectorised helpers of the primitive kernels (included by _dmp_core.pxd).
 *
 * Built with -fopenmp-simd (no OpenMP runtime): the `omp simd` pragmas let the compiler
 * vectorise the reductions. target_clones compiles an AVX2/FMA variant next to the portable
 * one (selected by CPU feature, not model) and picks it at load time, so wheels stay portable.
 */
#ifndef MP_GYM_SIMD_H
#define MP_GYM_SIMD_H

#include <stddef.h>
#include <math.h>

#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
#define MPG_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define MPG_CLONES
#endif

/* exp(-e[i]) for e[i] >= 0, and zero where e[i] >= cutoff; returns the sum of the results.
 * exp(x) = 2^k p(r) with k = round(x / ln 2), r = x - k ln 2, |r| <= ln(2)/2, p the degree-13
 * Taylor polynomial (truncation error < 5e-18 relative, below one ulp). k is rounded with the
 * 1.5 * 2^52 shifter and 2^k assembled from its bits, so the loop vectorises without
 * double-to-integer conversions. Inputs are clamped to x >= -700 (exp(-700) ~ 1e-304). */
MPG_CLONES double mpg_exp_neg(double *e, ptrdiff_t n, double cutoff) {
    const double log2e = 1.4426950408889634;
    const double ln2_hi = 0.6931471805599453;
    const double ln2_lo = 2.3190468138462996e-17;
    const double shifter = 6755399441055744.0; /* 1.5 * 2^52 */
    double total = 0.0;
#pragma omp simd reduction(+ : total)
    for (ptrdiff_t i = 0; i < n; ++i) {
        double x = e[i] < 700.0 ? -e[i] : -700.0;
        double keep = e[i] < cutoff ? 1.0 : 0.0;
        double shifted = x * log2e + shifter;
        double kf = shifted - shifter;
        double r = (x - kf * ln2_hi) - kf * ln2_lo;
        double p = 1.0 / 6227020800.0;
        p = p * r + 1.0 / 479001600.0;
        p = p * r + 1.0 / 39916800.0;
        p = p * r + 1.0 / 3628800.0;
        p = p * r + 1.0 / 362880.0;
        p = p * r + 1.0 / 40320.0;
        p = p * r + 1.0 / 5040.0;
        p = p * r + 1.0 / 720.0;
        p = p * r + 1.0 / 120.0;
        p = p * r + 1.0 / 24.0;
        p = p * r + 1.0 / 6.0;
        p = p * r + 0.5;
        p = p * r + 1.0;
        p = p * r + 1.0;
        /* the low 52 bits of `shifted` hold k (two's complement around 2^51) */
        long long bits;
        __builtin_memcpy(&bits, &shifted, sizeof bits);
        long long scale_bits = (bits + 1023) << 52;
        double two_k;
        __builtin_memcpy(&two_k, &scale_bits, sizeof two_k);
        double v = keep * p * two_k;
        e[i] = v;
        total += v;
    }
    return total;
}

/* sum_i a[i] * b[i] */
MPG_CLONES double mpg_dot(const double *a, const double *b, ptrdiff_t n) {
    double s = 0.0;
#pragma omp simd reduction(+ : s)
    for (ptrdiff_t i = 0; i < n; ++i) s += a[i] * b[i];
    return s;
}

#endif
