/* Helpers shared by the C kernels of flexiclip.native: exp, and vector loops over short rows.
 *
 * Each kernel is one .c file that includes this header; flexiclip.native.compile hashes
 * the headers with the source, so a change here rebuilds every kernel. The including file
 * defines `real` (float or double) and REAL_IS_DOUBLE, as the build does with -D.
 */
#ifndef FLEXICLIP_NATIVE_SIMD_H
#define FLEXICLIP_NATIVE_SIMD_H

#include <math.h>
#include <stdint.h>
#include <string.h>

typedef int64_t idx;

#if REAL_IS_DOUBLE
static inline real exp_r(real x) { return exp(x); }
#else
/* expf to about 2 ulp (Cephes' polynomial), branch-free so loops of it vectorise; NaN stays NaN;
 * clamped to [-87, 88]. */
static inline float exp_r(float x) {
    x = x > 88.0f ? 88.0f : x;
    x = x < -87.0f ? -87.0f : x;
    const float fx = (x * 1.44269504088896341f + 12582912.0f) - 12582912.0f;
    const float r = x - fx * 0.693359375f + fx * 2.12194440e-4f;
    float y = 1.9875691500e-4f;
    y = y * r + 1.3981999507e-3f;
    y = y * r + 8.3334519073e-3f;
    y = y * r + 4.1665795894e-2f;
    y = y * r + 1.6666665459e-1f;
    y = y * r + 5.0000001201e-1f;
    y = y * r * r + r + 1.0f;
    union { int32_t i; float f; } scale;
    scale.i = ((int32_t)fx + 127) << 23;
    return y * scale.f;
}
#endif

/* Explicit vectors (GCC/clang extension) for the loops over a head's width: without
 * -ffast-math the compiler would not vectorise a float sum, nor prove that rows do not overlap. */
typedef real vec __attribute__((vector_size(32)));
#define VL ((idx)(32 / sizeof(real)))

static inline vec load(const real *p) { vec x; memcpy(&x, p, sizeof x); return x; }
static inline void store(real *p, vec x) { memcpy(p, &x, sizeof x); }

static inline real dot(const real *a, const real *b, idx n) {
    idx i = 0;
    vec acc = {0};
    for (; i + VL <= n; i += VL) acc += load(a + i) * load(b + i);
    real t[VL];
    memcpy(t, &acc, sizeof acc);
    for (idx w = VL / 2; w > 0; w /= 2)
        for (idx l = 0; l < w; ++l) t[l] += t[l + w];
    real s = t[0];
    for (; i < n; ++i) s += a[i] * b[i];
    return s;
}

static inline void axpy(real a, const real *x, real *y, idx n) {
    idx i = 0;
    for (; i + VL <= n; i += VL) store(y + i, load(y + i) + a * load(x + i));
    for (; i < n; ++i) y[i] += a * x[i];
}

#endif
