/* The Poisson solver's layout changes (flexiclip.deform.poisson_solver), in C.
 *
 * The solver works on float64 columns, one per frame and coordinate: row 2 f + a, column
 * 2 n + k holds J[n, f, k, a]. Between that layout and the (N, F, 2, 2) Jacobians of the
 * caller's precision, torch's strided copy of 2-wide dimensions ran at 6 ns an entry; one
 * plain loop each way here. Built with -Dreal=float or -Dreal=double (the caller's side).
 */
#ifndef real
#define real float
#endif

#include <stdint.h>

typedef int64_t idx;

/* cols (F, 2, N, 2) double: cols[f][a][n][k] = jac[n][f][k][a], from jac (N, F, 2, 2) real. */
void jacobians_to_columns(idx N, idx F, const real *restrict jac, double *restrict cols) {
    for (idx n = 0; n < N; ++n)
        for (idx f = 0; f < F; ++f) {
            const real *j = jac + (n * F + f) * 4;
            double *c = cols + f * 4 * N + 2 * n;
            c[0] = (double)j[0];           /* a 0, k 0 */
            c[1] = (double)j[2];           /* a 0, k 1 */
            c[2 * N] = (double)j[1];       /* a 1, k 0 */
            c[2 * N + 1] = (double)j[3];   /* a 1, k 1 */
        }
}

/* jac (N, F, 2, 2) real: jac[n][f][k][a] = cols[f][a][n][k], from cols (F, 2, N, 2) double. */
void columns_to_jacobians(idx N, idx F, const double *restrict cols, real *restrict jac) {
    for (idx f = 0; f < F; ++f) {
        const double *c = cols + f * 4 * N;
        for (idx n = 0; n < N; ++n) {
            real *j = jac + (n * F + f) * 4;
            j[0] = (real)c[2 * n];
            j[1] = (real)c[2 * N + 2 * n];
            j[2] = (real)c[2 * n + 1];
            j[3] = (real)c[2 * N + 2 * n + 1];
        }
    }
}
