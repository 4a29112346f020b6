/* The elementwise and attention parts of one Euler step (flexiclip.motion.euler_integration).
 *
 * The step's four matrix products stay with the BLAS (torch.addmm); what lies between them,
 * a handful of passes over (F, 64) tensors each in torch, is one pass here: the temporal
 * attention of each face's query over its newest W - 1 tokens, and the SiLUs with their
 * derivatives from the saved sigmoid. Built with -Dreal=float or -Dreal=double.
 *
 * Shapes (C-contiguous): q (F, H, D) the step's scaled queries; kv the first of its nw
 * tokens, token j of face f at kv + (j F + f) 2HD (keys, then values, each (H, D));
 * mixed, d_mixed, d_q (F, HD); weights (F, H, L), L = W - 1, slot j for token j.
 */
#ifndef real
#define real float
#define REAL_IS_DOUBLE 0
#endif

#include "simd.h"

#define MAX_LAGS 64

void attend_forward(idx F, idx H, idx D, idx L, idx nw, const real *q, const real *kv, real *mixed,
                    real *weights) {
    const idx HD = H * D, C = 2 * HD;
    if (nw > MAX_LAGS || nw > L) return; /* the caller checks */
    for (idx f = 0; f < F; ++f) {
        for (idx h = 0; h < H; ++h) {
            const real *qf = q + f * HD + h * D;
            real *w = weights + (f * H + h) * L, *m = mixed + f * HD + h * D;
            real score[MAX_LAGS], top = -INFINITY, total = 0;
            for (idx j = 0; j < nw; ++j) {
                score[j] = dot(qf, kv + (j * F + f) * C + h * D, D);
                top = score[j] > top || score[j] != score[j] ? score[j] : top;
            }
            for (idx j = 0; j < nw; ++j) total += (score[j] = exp_r(score[j] - top));
            for (idx c = 0; c < D; ++c) m[c] = 0;
            for (idx j = 0; j < L; ++j) w[j] = j < nw ? score[j] / total : 0;
            for (idx j = 0; j < nw; ++j) axpy(w[j], kv + (j * F + f) * C + HD + h * D, m, D);
        }
    }
}

/* set (fresh) or add (otherwise) y = a x over n entries */
static inline void put(int fresh, real a, const real *x, real *y, idx n) {
    if (fresh)
        for (idx c = 0; c < n; ++c) y[c] = a * x[c];
    else
        axpy(a, x, y, n);
}

/* d_kv (same layout as kv) is accumulated, except that the gradient of the first `fresh`
 * tokens is written (the loop reaches them for the first time: no zeroing pass); d_q is written. */
void attend_backward(idx F, idx H, idx D, idx L, idx nw, idx fresh, const real *q, const real *kv,
                     const real *weights, const real *d_mixed, real *d_kv, real *d_q) {
    const idx HD = H * D, C = 2 * HD;
    if (nw > MAX_LAGS || nw > L) return;
    for (idx f = 0; f < F; ++f) {
        for (idx h = 0; h < H; ++h) {
            const real *qf = q + f * HD + h * D, *g = d_mixed + f * HD + h * D, *w = weights + (f * H + h) * L;
            real *dq = d_q + f * HD + h * D;
            real dw[MAX_LAGS], mean = 0;
            for (idx j = 0; j < nw; ++j) {
                const idx tok = (j * F + f) * C;
                dw[j] = dot(kv + tok + HD + h * D, g, D);
                mean += w[j] * dw[j];
                put(j < fresh, w[j], g, d_kv + tok + HD + h * D, D);
            }
            for (idx c = 0; c < D; ++c) dq[c] = 0;
            for (idx j = 0; j < nw; ++j) {
                const idx tok = (j * F + f) * C;
                const real ds = w[j] * (dw[j] - mean);
                put(j < fresh, ds, qf, d_kv + tok + h * D, D);
                axpy(ds, kv + tok + h * D, dq, D);
            }
        }
    }
}

/* a = SiLU(h), sig = sigmoid(h) over n entries */
void silu_forward(idx n, const real *h, real *a, real *sig) {
    for (idx j = 0; j < n; ++j) {
        const real s = (real)1 / ((real)1 + exp_r(-h[j]));
        sig[j] = s;
        a[j] = h[j] * s;
    }
}

/* out = g SiLU'(h) = g sig (1 + h (1 - sig)) over n entries */
void silu_backward(idx n, const real *g, const real *h, const real *sig, real *out) {
    for (idx j = 0; j < n; ++j) out[j] = g[j] * sig[j] * ((real)1 + h[j] * ((real)1 - sig[j]));
}

/* out = g SiLU'(h) over rows x cols entries, and each column's sum of out added into
 * col_sum (double: a bias's gradient summed over every frame and face, without another pass). */
void silu_backward_sum(idx rows, idx cols, const real *restrict g, const real *restrict h,
                       const real *restrict sig, real *restrict out, double *restrict col_sum) {
    silu_backward(rows * cols, g, h, sig, out);
    for (idx r = 0; r < rows; ++r) /* (the rows just written are still in cache) */
        for (idx c = 0; c < cols; ++c) col_sum[c] += (double)out[r * cols + c];
}
