/* Per-face Jacobians of a deformed triangle mesh and their backward (flexiclip.mesh.jacobians).
 *
 * J[b, f] = [p1 - p0, p2 - p0] E^-1[f], i.e. J[b, f, k, a] = sum_c x[b, v_c(f), k] G[f, c, a] with the
 * corner weights G[f, 0] = -(E^-1[f, 0] + E^-1[f, 1]), G[f, 1] = E^-1[f, 0], G[f, 2] = E^-1[f, 1]
 * (rows of E^-1). One pass over the faces replaces three gathers, two subtractions, a stack and a
 * batched 2 x 2 product; the backward scatters d x[v_c(f)] += dJ[f] G[f, c]^T, face by face (one
 * thread: no races).
 *
 * Shapes (C-contiguous): x (B, V, 2); faces (F, 3) int64; inv (F, 2, 2); jac, d_jac (B, F, 2, 2);
 * d_x (B, V, 2), accumulated.
 */
#include <stdint.h>

#ifndef real
#define real float
#endif

typedef int64_t idx;

void jacobians_forward(idx B, idx V, idx F, const real *x, const idx *faces, const real *inv, real *jac) {
    for (idx b = 0; b < B; ++b) {
        const real *xb = x + b * V * 2;
        real *jb = jac + b * F * 4;
        for (idx f = 0; f < F; ++f) {
            const real *p0 = xb + 2 * faces[3 * f], *p1 = xb + 2 * faces[3 * f + 1], *p2 = xb + 2 * faces[3 * f + 2];
            const real *e = inv + 4 * f;
            const real d00 = p1[0] - p0[0], d01 = p2[0] - p0[0], d10 = p1[1] - p0[1], d11 = p2[1] - p0[1];
            real *j = jb + 4 * f;
            j[0] = d00 * e[0] + d01 * e[2];
            j[1] = d00 * e[1] + d01 * e[3];
            j[2] = d10 * e[0] + d11 * e[2];
            j[3] = d10 * e[1] + d11 * e[3];
        }
    }
}

void jacobians_backward(idx B, idx V, idx F, const idx *faces, const real *inv, const real *d_jac, real *d_x) {
    for (idx b = 0; b < B; ++b) {
        const real *gb = d_jac + b * F * 4;
        real *db = d_x + b * V * 2;
        for (idx f = 0; f < F; ++f) {
            const real *e = inv + 4 * f, *g = gb + 4 * f;
            /* d D = dJ E^-T: the gradient of the edges p1 - p0 (column 0) and p2 - p0 (column 1) */
            const real e00 = g[0] * e[0] + g[1] * e[1], e01 = g[0] * e[2] + g[1] * e[3];
            const real e10 = g[2] * e[0] + g[3] * e[1], e11 = g[2] * e[2] + g[3] * e[3];
            real *q0 = db + 2 * faces[3 * f], *q1 = db + 2 * faces[3 * f + 1], *q2 = db + 2 * faces[3 * f + 2];
            q1[0] += e00; q1[1] += e10;
            q2[0] += e01; q2[1] += e11;
            q0[0] -= e00 + e01; q0[1] -= e10 + e11;
        }
    }
}
