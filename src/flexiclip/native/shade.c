/* The renderer's texture reads and their scatter into the output (flexiclip.render.span_shading).
 *
 * For each span (a triangle's run of samples on one sample row) and each of its samples:
 * the grid coordinate through the triangle's affine map, a bilinear read of the 4-channel
 * atlas with grid_sample's conventions (align_corners=False, zero padding), and a scatter
 * into the output buffer at base[s] + c * cstride, scaled by inv_ss2; base[s] < 0 skips a
 * sample (the caller composites it elsewhere). The backward reads the output's gradient at
 * the same places and sums the map's gradient per span, then per triangle.
 *
 * Shapes: spans (R,) int64 tri, row, c0, len, start; base (S,) int64; grid (6, T) real;
 * atlas (Ha, Wa, 4) real (channels last); out / d_out the caller's flat buffer; d_grid (6, T) real.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#ifndef real
#define real float
#endif

typedef int64_t idx;

/* Spans ahead whose output cells are prefetched. A triangle's spans lie on consecutive rows, so
 * each span's cells are new cache lines in each of the four channel planes; fetched this far
 * ahead, a forward call at 24 frames of 256² (198k spans, 531k samples) runs in 6.8 ms instead
 * of 8.7 (1 thread). Inlined by force: GCC would otherwise call it, and lose the gain. */
#define PREFETCH_SPANS 8

/* The cells of span r + PREFETCH_SPANS, into cache (for writing when rw = 1; rw is a constant at each call). */
static inline __attribute__((always_inline)) void prefetch_span(const real *buf, idx r, idx R, const idx *span_start, const idx *base,
                                 idx cstride, int rw) {
    if (r + PREFETCH_SPANS >= R) return;
    const idx b = base[span_start[r + PREFETCH_SPANS]];
    if (b < 0) return;
    if (rw)
        for (idx c = 0; c < 4; ++c) __builtin_prefetch(buf + b + c * cstride, 1, 1);
    else
        for (idx c = 0; c < 4; ++c) __builtin_prefetch(buf + b + c * cstride, 0, 1);
}

/* A texel's four channels (the atlas is channels-last), as one vector (GCC/clang extension). */
typedef real texel __attribute__((vector_size(4 * sizeof(real))));

static inline texel fetch(const real *p) {
    texel t;
    memcpy(&t, p, sizeof t);
    return t;
}

/* The four texels around grid point (gx, gy) and their weights, grid_sample's way. */
typedef struct {
    idx at[4];   /* offsets of the texels' first channel; -1 outside the atlas */
    real w[4];   /* nw, ne, sw, se weights */
    real dx[4];  /* d weight / d ix */
    real dy[4];  /* d weight / d iy */
} Taps;

static inline int taps(real gx, real gy, idx Ha, idx Wa, Taps *t) {
    const real ix = ((gx + 1) * (real)Wa - 1) / 2, iy = ((gy + 1) * (real)Ha - 1) / 2;
    /* well outside the atlas no tap reaches it (and NaN lands here): zero, as grid_sample;
     * nearer, each tap is checked on its own below */
    if (!(ix > -2 && ix < (real)(Wa + 1) && iy > -2 && iy < (real)(Ha + 1))) return 0;
    const real x0 = floor(ix), y0 = floor(iy);
    const real ex = ix - x0, ey = iy - y0, fx = 1 - ex, fy = 1 - ey;
    const idx xi = (idx)x0, yi = (idx)y0;
    const idx xs[4] = {xi, xi + 1, xi, xi + 1}, ys[4] = {yi, yi, yi + 1, yi + 1};
    t->w[0] = fx * fy; t->w[1] = ex * fy; t->w[2] = fx * ey; t->w[3] = ex * ey;
    t->dx[0] = -fy; t->dx[1] = fy; t->dx[2] = -ey; t->dx[3] = ey;
    t->dy[0] = -fx; t->dy[1] = -ex; t->dy[2] = fx; t->dy[3] = ex;
    for (int k = 0; k < 4; ++k)
        t->at[k] = (xs[k] >= 0 && xs[k] < Wa && ys[k] >= 0 && ys[k] < Ha) ? 4 * (ys[k] * Wa + xs[k]) : -1;
    return 1;
}

/* The span's grid map: gx = ix0 + sx * col, gy = iy0 + sy * col (as the torch code writes it). */
static inline void span_map(const real *grid, idx T, idx tri, idx row, real k, real *ix0, real *sx, real *iy0,
                            real *sy, real *yc) {
    const real *g = grid + tri;
    *yc = ((real)row + (real)0.5) / k;
    *ix0 = g[0] * ((real)0.5 / k) + g[T] * *yc + g[2 * T];
    *iy0 = g[3 * T] * ((real)0.5 / k) + g[4 * T] * *yc + g[5 * T];
    *sx = g[0] / k;
    *sy = g[3 * T] / k;
}

void shade_forward(idx R, idx T, idx Ha, idx Wa, real k, real inv_ss2, idx cstride, const idx *span_tri,
                   const idx *span_row, const idx *span_c0, const idx *span_len, const idx *span_start,
                   const idx *base, const real *grid, const real *atlas, real *out) {
    for (idx r = 0; r < R; ++r) {
        real ix0, sx, iy0, sy, yc;
        prefetch_span(out, r, R, span_start, base, cstride, 1);
        span_map(grid, T, span_tri[r], span_row[r], k, &ix0, &sx, &iy0, &sy, &yc);
        /* neighbouring samples of a span often share their output cell (supersampling):
         * sum a run of them before one read-modify-write per channel */
        idx run = -1;
        texel v = {0, 0, 0, 0};
        for (idx j = 0; j < span_len[r]; ++j) {
            const idx s = span_start[r] + j, b = base[s];
            if (b < 0) continue;
            const real col = (real)(span_c0[r] + j);
            Taps t;
            if (!taps(ix0 + sx * col, iy0 + sy * col, Ha, Wa, &t)) continue;
            if (b != run) {
                if (run >= 0)
                    for (idx c = 0; c < 4; ++c) out[run + c * cstride] += v[c];
                run = b;
                v = (texel){0, 0, 0, 0};
            }
            for (int q = 0; q < 4; ++q)
                if (t.at[q] >= 0) v += fetch(atlas + t.at[q]) * (t.w[q] * inv_ss2);
        }
        if (run >= 0)
            for (idx c = 0; c < 4; ++c) out[run + c * cstride] += v[c];
    }
}

void shade_backward(idx R, idx T, idx Ha, idx Wa, real k, real inv_ss2, idx cstride, const idx *span_tri,
                    const idx *span_row, const idx *span_c0, const idx *span_len, const idx *span_start,
                    const idx *base, const real *grid, const real *atlas, const real *d_out, real *d_grid) {
    const real hx = (real)Wa / 2, hy = (real)Ha / 2;
    for (idx r = 0; r < R; ++r) {
        real ix0, sx, iy0, sy, yc;
        prefetch_span(d_out, r, R, span_start, base, cstride, 0);
        span_map(grid, T, span_tri[r], span_row[r], k, &ix0, &sx, &iy0, &sy, &yc);
        /* sums over the span of d gx, d gx * col, d gy, d gy * col */
        real gx_sum = 0, gxc_sum = 0, gy_sum = 0, gyc_sum = 0;
        for (idx j = 0; j < span_len[r]; ++j) {
            const idx s = span_start[r] + j, b = base[s];
            if (b < 0) continue;
            const real col = (real)(span_c0[r] + j);
            Taps t;
            if (!taps(ix0 + sx * col, iy0 + sy * col, Ha, Wa, &t)) continue;
            const texel g = (texel){d_out[b], d_out[b + cstride], d_out[b + 2 * cstride], d_out[b + 3 * cstride]} * inv_ss2;
            real dix = 0, diy = 0;
            for (int q = 0; q < 4; ++q)
                if (t.at[q] >= 0) {
                    const texel p = fetch(atlas + t.at[q]) * g; /* d value / d weight of tap q, per channel */
                    const real dv = (p[0] + p[1]) + (p[2] + p[3]);
                    dix += dv * t.dx[q];
                    diy += dv * t.dy[q];
                }
            dix *= hx;
            diy *= hy;
            gx_sum += dix;
            gxc_sum += dix * col;
            gy_sum += diy;
            gyc_sum += diy * col;
        }
        /* gx = g0 (0.5 + col) / k + g1 yc + g2, gy likewise with g3, g4, g5 */
        real *d = d_grid + span_tri[r];
        d[0] += (gx_sum * (real)0.5 + gxc_sum) / k;
        d[T] += gx_sum * yc;
        d[2 * T] += gx_sum;
        d[3 * T] += (gy_sum * (real)0.5 + gyc_sum) / k;
        d[4 * T] += gy_sum * yc;
        d[5 * T] += gy_sum;
    }
}
