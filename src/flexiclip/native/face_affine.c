/* Each deformed face's affine map back to its rest triangle, and its backward
 * (flexiclip.render.face_affine).
 *
 * For corners a, b, c of a face (deformed canvas) and its rest edges R = [rb - ra, rc - ra]
 * (columns) and rest origin ra: D = [b - a, c - a], det = det D (replaced by min_det where
 * |det| < min_det: a collapsed face keeps a finite inverse), M = R D^-1, t = ra - M a. The map
 * x -> M x + t is written as the six rows (M00, M01, t0, M10, M11, t1). One pass over the
 * faces replaces about forty tensor ops, and its backward the selects' full-size zeroed
 * gradients and their sums. Built with -ffp-contract=off: the torch code's roundings.
 *
 * Shapes (C-contiguous): corners (n, F, 3, 2); rest_edges (F, 2, 2); rest_origin (F, 2);
 * maps, d_maps (6, n F); d_corners (n, F, 3, 2), written.
 */
#include <math.h>
#include <stdint.h>

#ifndef real
#define real float
#endif

typedef int64_t idx;

void affine_forward(idx n, idx F, real min_det, const real *corners, const real *rest_edges,
                    const real *rest_origin, real *maps) {
    const idx T = n * F;
    for (idx i = 0; i < T; ++i) {
        const idx f = i % F;
        const real *p = corners + 6 * i, *r = rest_edges + 4 * f, *o = rest_origin + 2 * f;
        const real e1x = p[2] - p[0], e1y = p[3] - p[1], e2x = p[4] - p[0], e2y = p[5] - p[1];
        real det = e1x * e2y - e2x * e1y;
        if (fabs((double)det) < (double)min_det) det = min_det;
        /* rows of D^-1 */
        const real i00 = e2y / det, i01 = -e2x / det, i10 = -e1y / det, i11 = e1x / det;
        const real m00 = r[0] * i00 + r[1] * i10, m01 = r[0] * i01 + r[1] * i11;
        const real m10 = r[2] * i00 + r[3] * i10, m11 = r[2] * i01 + r[3] * i11;
        maps[i] = m00;
        maps[T + i] = m01;
        maps[2 * T + i] = o[0] - (m00 * p[0] + m01 * p[1]);
        maps[3 * T + i] = m10;
        maps[4 * T + i] = m11;
        maps[5 * T + i] = o[1] - (m10 * p[0] + m11 * p[1]);
    }
}

void affine_backward(idx n, idx F, real min_det, const real *corners, const real *rest_edges,
                     const real *d_maps, real *d_corners) {
    const idx T = n * F;
    for (idx i = 0; i < T; ++i) {
        const idx f = i % F;
        const real *p = corners + 6 * i, *r = rest_edges + 4 * f;
        const real e1x = p[2] - p[0], e1y = p[3] - p[1], e2x = p[4] - p[0], e2y = p[5] - p[1];
        const real raw = e1x * e2y - e2x * e1y;
        const int clamped = fabs((double)raw) < (double)min_det;
        const real det = clamped ? min_det : raw;
        const real i00 = e2y / det, i01 = -e2x / det, i10 = -e1y / det, i11 = e1x / det;
        const real m00 = r[0] * i00 + r[1] * i10, m01 = r[0] * i01 + r[1] * i11;
        const real m10 = r[2] * i00 + r[3] * i10, m11 = r[2] * i01 + r[3] * i11;
        const real dt0 = d_maps[2 * T + i], dt1 = d_maps[5 * T + i];
        /* t = o - M a */
        const real dm00 = d_maps[i] - dt0 * p[0], dm01 = d_maps[T + i] - dt0 * p[1];
        const real dm10 = d_maps[3 * T + i] - dt1 * p[0], dm11 = d_maps[4 * T + i] - dt1 * p[1];
        real da_x = -(m00 * dt0 + m10 * dt1), da_y = -(m01 * dt0 + m11 * dt1);
        /* M = R inv: d inv = R^T dM */
        const real di00 = r[0] * dm00 + r[2] * dm10, di01 = r[0] * dm01 + r[2] * dm11;
        const real di10 = r[1] * dm00 + r[3] * dm10, di11 = r[1] * dm01 + r[3] * dm11;
        /* inv = adj / det: d adj = d inv / det, d det = -sum(d inv * inv) / det (0 where clamped) */
        const real dd = clamped ? (real)0 : -(di00 * i00 + di01 * i01 + di10 * i10 + di11 * i11) / det;
        real de2y = di00 / det + dd * e1x, de2x = -di01 / det - dd * e1y;
        real de1y = -di10 / det - dd * e2x, de1x = di11 / det + dd * e2y;
        real *q = d_corners + 6 * i;
        q[2] = de1x;
        q[3] = de1y;
        q[4] = de2x;
        q[5] = de2y;
        q[0] = da_x - de1x - de2x;
        q[1] = da_y - de1y - de2y;
    }
}
