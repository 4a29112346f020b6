/* Solves with a sparse LU factor Pr A Pc = L U (flexiclip.deform.sparse_cholesky's native backend).
 *
 * x = A^-1 b for the K columns of b at once: b, x (n, K) row-major, so that each row's K values
 * are contiguous and every product of the sweeps is a vector operation over them. The factor is
 * SuperLU's (scipy's splu, symmetric mode) in CSR: L's strict lower part (unit diagonal),
 * U's strict upper part and the inverse of its diagonal; perm_r / perm_c as scipy gives them
 * ((Pr b)[perm_r[i]] = b[i], x[i] = z[perm_c[i]]). A row's columns are done 32 at a time in four
 * vector accumulators (then 8, then one by one): the sweep's row reads stay in cache, and the
 * accumulators hide the multiply-add latency. SuperLU's own solve, or CHOLMOD's through cholespy,
 * is 3-4x slower on the Poisson solver's (1024, 48) right-hand sides (one thread).
 * Built for double only (-Dreal=double; the systems are float64).
 */
#include <stdint.h>
#include <string.h>

typedef int64_t idx;
typedef double v8 __attribute__((vector_size(64)));

static inline v8 ld(const double *p) { v8 x; memcpy(&x, p, sizeof x); return x; }
static inline void st(double *p, v8 x) { memcpy(p, &x, sizeof x); }

/* y_i = (y_i - sum_p val[p] y_{col[p]}) * scale_i (scale NULL: 1) for every row i, in order
 * (reverse = 0) or backwards; the rows col[p] are those done before row i. */
static void sweep(idx n, idx K, int reverse, const int32_t *ptr, const int32_t *col, const double *val,
                  const double *scale, double *y) {
    idx c0 = 0;
    for (; c0 + 32 <= K; c0 += 32)
        for (idx s = 0; s < n; ++s) {
            const idx i = reverse ? n - 1 - s : s;
            double *yi = y + i * K + c0;
            v8 a0 = ld(yi), a1 = ld(yi + 8), a2 = ld(yi + 16), a3 = ld(yi + 24);
            for (idx p = ptr[i]; p < ptr[i + 1]; ++p) {
                const double *yj = y + (idx)col[p] * K + c0;
                const double v = val[p];
                a0 -= v * ld(yj);
                a1 -= v * ld(yj + 8);
                a2 -= v * ld(yj + 16);
                a3 -= v * ld(yj + 24);
            }
            if (scale) {
                const double d = scale[i];
                a0 *= d; a1 *= d; a2 *= d; a3 *= d;
            }
            st(yi, a0); st(yi + 8, a1); st(yi + 16, a2); st(yi + 24, a3);
        }
    for (; c0 + 8 <= K; c0 += 8)
        for (idx s = 0; s < n; ++s) {
            const idx i = reverse ? n - 1 - s : s;
            double *yi = y + i * K + c0;
            v8 a = ld(yi);
            for (idx p = ptr[i]; p < ptr[i + 1]; ++p) a -= val[p] * ld(y + (idx)col[p] * K + c0);
            if (scale) a *= scale[i];
            st(yi, a);
        }
    for (; c0 < K; ++c0)
        for (idx s = 0; s < n; ++s) {
            const idx i = reverse ? n - 1 - s : s;
            double a = y[i * K + c0];
            for (idx p = ptr[i]; p < ptr[i + 1]; ++p) a -= val[p] * y[(idx)col[p] * K + c0];
            if (scale) a *= scale[i];
            y[i * K + c0] = a;
        }
}

/* x = A^-1 b; y is an (n, K) scratch. */
void lu_solve(idx n, idx K, const int32_t *perm_r, const int32_t *perm_c, const int32_t *l_ptr,
              const int32_t *l_col, const double *l_val, const int32_t *u_ptr, const int32_t *u_col,
              const double *u_val, const double *u_diag_inv, const double *restrict b, double *restrict y,
              double *restrict x) {
    for (idx i = 0; i < n; ++i) memcpy(y + (idx)perm_r[i] * K, b + i * K, (size_t)K * sizeof(double));
    sweep(n, K, 0, l_ptr, l_col, l_val, 0, y);
    sweep(n, K, 1, u_ptr, u_col, u_val, u_diag_inv, y);
    for (idx i = 0; i < n; ++i) memcpy(x + i * K, y + (idx)perm_c[i] * K, (size_t)K * sizeof(double));
}
