/* The renderer's composite of premultiplied RGBA over the background, and its backward
 * (flexiclip.render.composite).
 *
 * For each pixel: alpha = clamp(a, 0, 1), rgb_c = clamp(c_c + (1 - alpha) bg_c, 0, 1). The
 * backward passes a gradient where its clamp did not bite (0 <= x <= 1, as torch.clamp's):
 * d c_c = open_c ? g_c : 0, and d a = alpha_open ? g_alpha - sum_c bg_c d c_c : 0. One pass each
 * way over the (n, 4, P) buffer instead of about ten torch passes; the clamps' inputs are
 * recomputed, not saved. Built with -ffp-contract=off: the same roundings as the torch code.
 *
 * Shapes (C-contiguous): prem (n, 4, P); bg (3,); rgb (n, 3, P); alpha (n, P); g_rgb (n, 3, P)
 * or NULL; g_alpha (n, P) or NULL; d_prem (n, 4, P).
 */
#include <stdint.h>

#ifndef real
#define real float
#endif

typedef int64_t idx;

static inline real clamp01(real x) { return x < 0 ? (real)0 : (x > 1 ? (real)1 : x); }

static inline int open01(real x) { return x >= 0 && x <= 1; }

void composite_forward(idx n, idx P, const real *prem, const real *bg, real *rgb, real *alpha) {
    const real b0 = bg[0], b1 = bg[1], b2 = bg[2];
    for (idx f = 0; f < n; ++f) {
        const real *c0 = prem + f * 4 * P, *c1 = c0 + P, *c2 = c1 + P, *a = c2 + P;
        real *r0 = rgb + f * 3 * P, *r1 = r0 + P, *r2 = r1 + P, *out_a = alpha + f * P;
        for (idx p = 0; p < P; ++p) {
            const real al = clamp01(a[p]), t = 1 - al;
            r0[p] = clamp01(c0[p] + t * b0);
            r1[p] = clamp01(c1[p] + t * b1);
            r2[p] = clamp01(c2[p] + t * b2);
            out_a[p] = al;
        }
    }
}

void composite_backward(idx n, idx P, const real *prem, const real *bg, const real *g_rgb, const real *g_alpha,
                        real *d_prem) {
    const real b0 = bg[0], b1 = bg[1], b2 = bg[2];
    for (idx f = 0; f < n; ++f) {
        const real *c0 = prem + f * 4 * P, *c1 = c0 + P, *c2 = c1 + P, *a = c2 + P;
        real *d0 = d_prem + f * 4 * P, *d1 = d0 + P, *d2 = d1 + P, *da = d2 + P;
        const real *ga = g_alpha ? g_alpha + f * P : 0;
        if (!g_rgb) {
            for (idx p = 0; p < P; ++p) {
                d0[p] = d1[p] = d2[p] = 0;
                da[p] = (ga && open01(a[p])) ? ga[p] : (real)0;
            }
            continue;
        }
        const real *g0 = g_rgb + f * 3 * P, *g1 = g0 + P, *g2 = g1 + P;
        for (idx p = 0; p < P; ++p) {
            const real t = 1 - clamp01(a[p]);
            const real e0 = open01(c0[p] + t * b0) ? g0[p] : (real)0;
            const real e1 = open01(c1[p] + t * b1) ? g1[p] : (real)0;
            const real e2 = open01(c2[p] + t * b2) ? g2[p] : (real)0;
            real dal = -(b0 * e0 + b1 * e1 + b2 * e2);
            if (ga) dal = dal + ga[p];
            d0[p] = e0;
            d1[p] = e1;
            d2[p] = e2;
            da[p] = open01(a[p]) ? dal : (real)0;
        }
    }
}
