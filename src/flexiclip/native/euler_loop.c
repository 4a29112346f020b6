/* The temporal module's whole Euler loop (flexiclip.motion.euler_integration), forward and backward.
 *
 * Each face's ODE is its own: the temporal attention looks at the face's own earlier tokens,
 * and only the weights are shared. So each step runs block of faces by block of faces, and a
 * block's rows go through all of the step (the token, the attention, the three layers of f_R,
 * the Euler update) while they are in cache, instead of one BLAS product or C pass over all
 * (F, 64) rows after another, each waiting on memory. The products keep a block's
 * accumulators in registers (the BLAS's register blocking, ROWS_PRODUCT); the backward adds
 * up the weight gradients one block at a time. Values equal the torch loop's to rounding.
 *
 * Built with -Dreal=float|double and the sizes fixed at compile time (flexiclip.native.euler_loop
 * builds one library per set): -DHID (f_R's width), -DKD (the attention's width H D, keys and
 * values each), -DNH (heads H).
 *
 * Shapes (C-contiguous; N frames, F faces, T = 2 KD a token, L = W - 1):
 *   q (N, F, KD) the scaled queries; the tokens' J^R-free part in its parts, kv_face (F, T)
 *   and kv_frame (N-1, T); saved: the tokens kv (N-1, F, T); f_R's first layer but C^R in its parts, h1 = pre_face[f] + pre_frame[t-1] +
 *   ctx[t-1, f] ws^T (+ C^R's fold product): pre_face (F, HID), pre_frame (N-1, HID), ctx
 *   (N-1, F, KD) (C^P of frames 1 ... N-1), ws (HID, KD) and its transpose ws_t; kvs (4, T);
 *   fold (KD, HID) and its transpose fold_t; w2 (HID, HID) and its transpose w2t; b2 (HID);
 *   w3 (4, HID); b3 (4); saved: h1 (N-1, F, HID), mixed (N-1, F, KD), h2 (N-1, F, HID),
 *   weights (N-1, F, NH, L); states (N, F, 4).
 */
#ifndef real
#define real float
#define REAL_IS_DOUBLE 0
#endif

#include "simd.h"

#ifndef HID
#define HID 64
#endif
#ifndef KD
#define KD 32
#endif
#ifndef NH
#define NH 2
#endif
#define HDIM (KD / NH)
#define TOK (2 * KD)
#define MAX_LAGS 64
/* faces per block: each step runs this many rows at a time, and the backward adds up their
 * weight gradients at once (32, 64 or 128 measured the same, benchmarks/README.md) */
#define BLOCK 16

/* The widest vectors the CPU has (AVX-512: 64 bytes), and how many accumulators fit in its registers. */
#if defined(__AVX512F__)
#define WIDE 64
#define ACCUMULATORS 24
#else
#define WIDE 32
#define ACCUMULATORS 12
#endif
typedef real wvec __attribute__((vector_size(WIDE)));
#define WL ((idx)(WIDE / sizeof(real)))
static inline wvec wload(const real *p) { wvec x; memcpy(&x, p, sizeof x); return x; }
static inline void wstore(real *p, wvec x) { memcpy(p, &x, sizeof x); }

/* Y[r, :] += sum_k X[r xr + k xk] M[k, :] for r < rows, k < inner: Y's rows n wide and contiguous,
 * M (inner x n) contiguous, n a compile-time constant. R rows at a time, their accumulators in
 * registers, so that each row of M is loaded once for R rows (the BLAS's register blocking); the
 * n % WL last columns, if any, one number at a time. */
#define ROWS_PRODUCT(NAME, n)                                                                         \
    static inline void NAME(real *restrict Y, idx rows, const real *restrict X, idx xr, idx xk,       \
                            idx inner, const real *restrict M) {                                      \
        enum { NV = (n) / WL, NVS = NV > 0 ? NV : 1,                                                  \
               R = ACCUMULATORS / NVS > 8 ? 8 : (ACCUMULATORS / NVS < 1 ? 1 : ACCUMULATORS / NVS) };  \
        idx r0 = 0;                                                                                   \
        for (; NV > 0 && r0 + R <= rows; r0 += R) {                                                   \
            wvec acc[R][NVS];                                                                         \
            for (idx r = 0; r < R; ++r)                                                               \
                for (idx c = 0; c < NV; ++c) acc[r][c] = wload(Y + (r0 + r) * (n) + c * WL);          \
            for (idx k = 0; k < inner; ++k) {                                                         \
                wvec m[NVS];                                                                          \
                for (idx c = 0; c < NV; ++c) m[c] = wload(M + k * (n) + c * WL);                      \
                for (idx r = 0; r < R; ++r) {                                                         \
                    const real x = X[(r0 + r) * xr + k * xk];                                         \
                    for (idx c = 0; c < NV; ++c) acc[r][c] += x * m[c];                               \
                }                                                                                     \
            }                                                                                         \
            for (idx r = 0; r < R; ++r)                                                               \
                for (idx c = 0; c < NV; ++c) wstore(Y + (r0 + r) * (n) + c * WL, acc[r][c]);          \
        }                                                                                             \
        for (; NV > 0 && r0 < rows; ++r0) {                                                           \
            wvec acc[NVS];                                                                            \
            for (idx c = 0; c < NV; ++c) acc[c] = wload(Y + r0 * (n) + c * WL);                       \
            for (idx k = 0; k < inner; ++k) {                                                         \
                const real x = X[r0 * xr + k * xk];                                                   \
                for (idx c = 0; c < NV; ++c) acc[c] += x * wload(M + k * (n) + c * WL);               \
            }                                                                                         \
            for (idx c = 0; c < NV; ++c) wstore(Y + r0 * (n) + c * WL, acc[c]);                       \
        }                                                                                             \
        for (idx c = NV * WL; c < (n); ++c)                                                           \
            for (idx r = 0; r < rows; ++r) {                                                          \
                real y = Y[r * (n) + c];                                                              \
                for (idx k = 0; k < inner; ++k) y += X[r * xr + k * xk] * M[k * (n) + c];             \
                Y[r * (n) + c] = y;                                                                   \
            }                                                                                         \
    }

ROWS_PRODUCT(product_hid, HID)
ROWS_PRODUCT(product_kd, KD)
ROWS_PRODUCT(product_tok, TOK)

static inline real sigmoid_r(real h) { return (real)1 / ((real)1 + exp_r(-h)); }

/* the temporal attention of one face's query over its nw newest tokens (the first at tok0,
 * the next ones stride apart): the mixed values (KD) and the weights (NH, L) */
static inline void attend_row(const real *qf, const real *tok0, idx stride, idx nw, idx L, real *mixed,
                              real *weights) {
    for (idx h = 0; h < NH; ++h) {
        real score[MAX_LAGS], top = -INFINITY, total = 0;
        real *w = weights + h * L, *m = mixed + h * HDIM;
        for (idx j = 0; j < nw; ++j) {
            score[j] = dot(qf + h * HDIM, tok0 + j * stride + h * HDIM, HDIM);
            top = score[j] > top || score[j] != score[j] ? score[j] : top;
        }
        for (idx j = 0; j < nw; ++j) total += (score[j] = exp_r(score[j] - top));
        for (idx c = 0; c < HDIM; ++c) m[c] = 0;
        for (idx j = 0; j < L; ++j) w[j] = j < nw ? score[j] / total : 0;
        for (idx j = 0; j < nw; ++j) axpy(w[j], tok0 + j * stride + KD + h * HDIM, m, HDIM);
    }
}

void euler_forward(idx N, idx F, idx W, real dtau, const real *q, const real *kv_face, const real *kv_frame,
                   real *kv, const real *pre_face,
                   const real *pre_frame, const real *ctx, const real *ws_t, real *h1s, const real *kvs,
                   const real *fold, const real *w2t, const real *b2, const real *w3, const real *b3,
                   real *mixed, real *h2s, real *weights, real *states) {
    const idx L = W - 1;
    if (L < 1 || L > MAX_LAGS) return; /* the caller checks */
    real a[BLOCK * HID]; /* the block's SiLU(h1), then SiLU(h2) */
    for (idx f = 0; f < F * 4; ++f) states[f] = 0;
    for (idx t = 1; t < N; ++t) {
        for (idx f0 = 0; f0 < F; f0 += BLOCK) {
            const idx count = f0 + BLOCK < F ? BLOCK : F - f0;
            const idx i = t - 1, s0 = t - W + 1 > 0 ? t - W + 1 : 0, nw = t - s0, row0 = i * F + f0;
            real *h1 = h1s + row0 * HID, *h2 = h2s + row0 * HID;
            for (idx r = 0; r < count; ++r) /* the first layer's face and frame terms, then C^P's */
                for (idx c = 0; c < HID; ++c) h1[r * HID + c] = pre_face[(f0 + r) * HID + c] + pre_frame[i * HID + c];
            product_hid(h1, count, ctx + row0 * KD, KD, 1, KD, ws_t);
            for (idx r = 0; r < count; ++r) /* the tokens: their face and frame terms, then the state's */
                for (idx c = 0; c < TOK; ++c)
                    kv[(row0 + r) * TOK + c] = kv_face[(f0 + r) * TOK + c] + kv_frame[i * TOK + c];
            product_tok(kv + row0 * TOK, count, states + row0 * 4, 4, 1, 4, kvs);
            for (idx r = 0; r < count; ++r)
                attend_row(q + (t * F + f0 + r) * KD, kv + (s0 * F + f0 + r) * TOK, F * TOK, nw, L,
                           mixed + (row0 + r) * KD, weights + (row0 + r) * NH * L);
            product_hid(h1, count, mixed + row0 * KD, KD, 1, KD, fold);
            for (idx c = 0; c < count * HID; ++c) a[c] = h1[c] * sigmoid_r(h1[c]);
            for (idx r = 0; r < count; ++r) memcpy(h2 + r * HID, b2, HID * sizeof(real));
            product_hid(h2, count, a, HID, 1, HID, w2t);
            for (idx c = 0; c < count * HID; ++c) a[c] = h2[c] * sigmoid_r(h2[c]);
            for (idx r = 0; r < count; ++r) {
                const real *cur = states + (row0 + r) * 4;
                real *next = states + (row0 + F + r) * 4;
                for (idx s = 0; s < 4; ++s) next[s] = cur[s] + dtau * (b3[s] + dot(a + r * HID, w3 + s * HID, HID));
            }
        }
    }
}

/* y[0:n] (+)= a x[0:n]: written on the first (fresh) use, added after */
static inline void put(int fresh, real a, const real *x, real *y, idx n) {
    if (fresh)
        for (idx c = 0; c < n; ++c) y[c] = a * x[c];
    else
        axpy(a, x, y, n);
}

/* d_ctx (N-1, F, KD) is written, d_kv (N-1, F, T) is scratch (the tokens' gradients, gathered
 * over the steps that see them); d_kv_face (F, T), d_kv_frame (N-1, T), d_pre_face (F, HID),
 * d_pre_frame (N-1, HID) and the weights' gradients d_kvs (4, T), d_ws (HID, KD), d_fold, d_w2,
 * d_b2 and d_w3 are added into */
void euler_backward(idx N, idx F, idx W, real dtau, const real *grad_states, const real *states, const real *q,
                    const real *kv, const real *ctx, const real *mixed, const real *h1s, const real *h2s,
                    const real *weights, const real *kvs, const real *ws, const real *fold_t, const real *w2,
                    const real *w3, real *d_q,
                    real *d_kv, real *d_kv_face, double *d_kv_frame, real *d_kvs, real *d_ctx, real *d_pre_face,
                    double *d_pre_frame, real *d_ws, real *d_fold, real *d_w2, double *d_b2, real *d_w3,
                    real *d_rate, real *gxs) {
    const idx L = W - 1;
    if (L < 1 || L > MAX_LAGS) return;
    /* the block's rows of one step: SiLU(h1), SiLU(h2), a gradient, h2's, h1's, C^R's */
    real a1[BLOCK * HID], a2[BLOCK * HID], g[BLOCK * HID], g_h2[BLOCK * HID], gh1[BLOCK * HID], gm[BLOCK * KD];
    for (idx c = 0; c < F * KD; ++c) d_q[c] = 0; /* frame 0's queries are not used */
    memcpy(gxs, grad_states + (N - 1) * F * 4, (size_t)(F * 4) * sizeof(real));
    for (idx t = N - 1; t > 0; --t) {
        for (idx f0 = 0; f0 < F; f0 += BLOCK) {
            const idx count = f0 + BLOCK < F ? BLOCK : F - f0;
            real *gx = gxs + f0 * 4;
            const idx i = t - 1, s0 = t - W + 1 > 0 ? t - W + 1 : 0, nw = t - s0, row0 = i * F + f0;
            /* the last step is the first to use its tokens; an earlier one meets only its oldest */
            const idx fresh = t == N - 1 ? nw : (t - W + 1 >= 0);
            const real *h1 = h1s + row0 * HID, *h2 = h2s + row0 * HID;
            real *dr = d_rate + row0 * 4, *dc = d_ctx + row0 * KD;
            for (idx c = 0; c < count * 4; ++c) dr[c] = gx[c] * dtau;
            memset(g, 0, sizeof(real) * (size_t)(count * HID));
            product_hid(g, count, dr, 4, 1, 4, w3); /* SiLU(h2)'s gradient */
            for (idx c = 0; c < count * HID; ++c) {
                const real sg = sigmoid_r(h2[c]);
                a2[c] = h2[c] * sg;
                g_h2[c] = g[c] * sg * ((real)1 + h2[c] * ((real)1 - sg));
            }
            for (idx r = 0; r < count; ++r)
                for (idx c = 0; c < HID; ++c) d_b2[c] += (double)g_h2[r * HID + c];
            memset(g, 0, sizeof(real) * (size_t)(count * HID));
            product_hid(g, count, g_h2, HID, 1, HID, w2); /* SiLU(h1)'s */
            for (idx c = 0; c < count * HID; ++c) {
                const real sg = sigmoid_r(h1[c]);
                a1[c] = h1[c] * sg;
                gh1[c] = g[c] * sg * ((real)1 + h1[c] * ((real)1 - sg));
            }
            memset(gm, 0, sizeof(real) * (size_t)(count * KD));
            product_kd(gm, count, gh1, HID, 1, HID, fold_t); /* C^R's */
            memset(dc, 0, sizeof(real) * (size_t)(count * KD));
            product_kd(dc, count, gh1, HID, 1, HID, ws); /* C^P's */
            for (idx r = 0; r < count; ++r) { /* the first layer's face and frame terms' */
                axpy(1, gh1 + r * HID, d_pre_face + (f0 + r) * HID, HID);
                for (idx c = 0; c < HID; ++c) d_pre_frame[i * HID + c] += (double)gh1[r * HID + c];
            }
            for (idx r = 0; r < count; ++r) {
                const idx f = f0 + r, row = row0 + r;
                const real *qf = q + (t * F + f) * KD, *wts = weights + row * NH * L;
                real *dq = d_q + (t * F + f) * KD;
                for (idx k = 0; k < KD; ++k) dq[k] = 0;
                for (idx h = 0; h < NH; ++h) {
                    real dw[MAX_LAGS], mean = 0;
                    const real *gmh = gm + r * KD + h * HDIM, *wh = wts + h * L;
                    for (idx j = 0; j < nw; ++j) {
                        const idx tok = ((s0 + j) * F + f) * TOK;
                        dw[j] = dot(kv + tok + KD + h * HDIM, gmh, HDIM);
                        mean += wh[j] * dw[j];
                        put(j < fresh, wh[j], gmh, d_kv + tok + KD + h * HDIM, HDIM);
                    }
                    for (idx j = 0; j < nw; ++j) {
                        const idx tok = ((s0 + j) * F + f) * TOK;
                        const real ds = wh[j] * (dw[j] - mean);
                        put(j < fresh, ds, qf + h * HDIM, d_kv + tok + h * HDIM, HDIM);
                        axpy(ds, kv + tok + h * HDIM, dq + h * HDIM, HDIM);
                    }
                }
                /* token t - 1 (made from x_{t-1}) has all its gradient now */
                const real *dtok = d_kv + row * TOK, *gs = grad_states + row * 4;
                for (idx s = 0; s < 4; ++s) gx[r * 4 + s] += gs[s] + dot(dtok, kvs + s * TOK, TOK);
                axpy(1, dtok, d_kv_face + f * TOK, TOK); /* its face and frame terms' */
                for (idx c = 0; c < TOK; ++c) d_kv_frame[i * TOK + c] += (double)dtok[c];
            }
            product_tok(d_kvs, 4, states + row0 * 4, 1, 4, count, d_kv + row0 * TOK); /* the state's weights' */
            /* the weight gradients of the block's rows of this step: G += U^T V */
            product_hid(d_w3, 4, dr, 1, 4, count, a2);
            product_hid(d_w2, HID, g_h2, 1, HID, count, a1);
            product_hid(d_fold, KD, mixed + row0 * KD, 1, KD, count, gh1);
            product_kd(d_ws, HID, gh1, 1, HID, count, ctx + row0 * KD);
        }
    }
}
