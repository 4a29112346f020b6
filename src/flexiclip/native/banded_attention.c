/* Causal banded attention over frames (flexiclip.motion.banded_mixing), forward and backward.
 *
 * Query t of face f and head h sees the keys of frames s = max(0, t-W+1) .. t of the same
 * face and head: a softmax over at most W scores, then the values' weighted sum. The torch
 * code computes all N x N scores and masks all but W per row (N = 24, W = 4: six times the
 * work, in three passes over memory); here each (t, f) touches its W tokens once.
 *
 * Shapes (C-contiguous): q, k, v, out, d_out, d_q, d_k, d_v (N, F, H, D), q already scaled;
 * weights (N, F, H, W), slot j for token s = t - W + 1 + j (zero for s < 0).
 * Built with -Dreal=float or -Dreal=double.
 */
#ifndef real
#define real float
#define REAL_IS_DOUBLE 0
#endif

#include "simd.h"

#define MAX_WINDOW 64

/* Faces f0 <= f < f1 of every frame. */
void banded_forward(idx N, idx F, idx H, idx D, idx W, idx f0, idx f1, const real *q, const real *k,
                    const real *v, real *out, real *weights) {
    const idx HD = H * D;
    if (W > MAX_WINDOW) return; /* the caller checks */
    for (idx t = 0; t < N; ++t) {
        const idx first = t - W + 1;
        for (idx f = f0; f < f1; ++f) {
            const idx row = t * F + f;
            for (idx h = 0; h < H; ++h) {
                const real *qt = q + row * HD + h * D;
                real *w = weights + (row * H + h) * W, *o = out + row * HD + h * D;
                real score[MAX_WINDOW], top = -INFINITY, total = 0;
                for (idx j = 0; j < W; ++j) {
                    const idx s = first + j;
                    score[j] = s < 0 ? -INFINITY : dot(qt, k + (s * F + f) * HD + h * D, D);
                    top = score[j] > top ? score[j] : top;
                }
                for (idx j = 0; j < W; ++j) {
                    score[j] = first + j < 0 ? 0 : exp_r(score[j] - top);
                    total += score[j];
                }
                for (idx c = 0; c < D; ++c) o[c] = 0;
                for (idx j = 0; j < W; ++j) {
                    const idx s = first + j;
                    w[j] = score[j] / total;
                    if (s < 0) continue;
                    axpy(w[j], v + (s * F + f) * HD + h * D, o, D);
                }
            }
        }
    }
}

/* d_q is written; d_k and d_v must be zero on entry (each token gets W queries' shares). */
void banded_backward(idx N, idx F, idx H, idx D, idx W, idx f0, idx f1, const real *q, const real *k,
                     const real *v, const real *weights, const real *d_out, real *d_q, real *d_k, real *d_v) {
    const idx HD = H * D;
    if (W > MAX_WINDOW) return;
    for (idx t = 0; t < N; ++t) {
        const idx first = t - W + 1;
        for (idx f = f0; f < f1; ++f) {
            const idx row = t * F + f;
            for (idx h = 0; h < H; ++h) {
                const real *qt = q + row * HD + h * D, *g = d_out + row * HD + h * D;
                const real *w = weights + (row * H + h) * W;
                real *dq = d_q + row * HD + h * D;
                real dw[MAX_WINDOW], mean = 0;
                for (idx j = 0; j < W; ++j) {
                    const idx s = first + j;
                    dw[j] = s < 0 ? 0 : dot(g, v + (s * F + f) * HD + h * D, D);
                    mean += w[j] * dw[j];
                }
                for (idx c = 0; c < D; ++c) dq[c] = 0;
                for (idx j = 0; j < W; ++j) {
                    const idx s = first + j;
                    if (s < 0) continue;
                    const idx at = (s * F + f) * HD + h * D;
                    const real ds = w[j] * (dw[j] - mean);
                    axpy(ds, k + at, dq, D);
                    axpy(ds, qt, d_k + at, D);
                    axpy(w[j], g, d_v + at, D);
                }
            }
        }
    }
}
