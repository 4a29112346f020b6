/* Scan conversion of triangles (flexiclip.render.rasterize.rasterize_triangles), in C.
 *
 * The same arithmetic as the torch code, operation by operation and in the same
 * precision (built with -Dreal=float or -Dreal=double), so every span and sample is
 * bit-identical to it: built with -ffp-contract=off (a * b + c rounds twice, as two torch
 * ops do). The caller allocates from upper bounds of the counts (rasterize_bound: rows and
 * column ranges per triangle, no row walks), and one pass writes the spans and samples
 * (rasterize_fill, which refuses to pass its capacities); rasterize_count gives the exact
 * counts for a second try.
 */
#include <math.h>
#include <stdint.h>

#ifndef real
#define real float
#endif

typedef int64_t idx;

static inline real min_r(real a, real b) { return a < b ? a : b; }
static inline real max_r(real a, real b) { return a > b ? a : b; }

/* The first covered column c0 and the count of one row's span; 0 where the row covers nothing. */
static inline idx row_span(const real *c, const idx *ep, const idx *eq, real y, idx width, idx *c0_out) {
    real xlo = INFINITY, xhi = -INFINITY;
    for (idx e = 0; e < 3; ++e) {
        const real px = c[2 * ep[e]], py = c[2 * ep[e] + 1], qx = c[2 * eq[e]], qy = c[2 * eq[e] + 1];
        const real dy = qy - py;
        const int flat = dy == 0;
        const real t = (y - py) / (flat ? (real)1 : dy);
        real x = px + t * (qx - px);
        x = y == py ? px : (y == qy ? qx : x);
        const real lo_y = min_r(py, qy), hi_y = max_r(py, qy);
        const int cross = !flat && y >= lo_y && y <= hi_y;
        const int horiz = flat && y == py;
        const real lo = cross ? x : (horiz ? min_r(px, qx) : INFINITY);
        const real hi = cross ? x : (horiz ? max_r(px, qx) : -INFINITY);
        xlo = lo < xlo || lo != lo ? lo : xlo; /* NaN wins, as in torch's amin / amax */
        xhi = hi > xhi || hi != hi ? hi : xhi;
    }
    if (!isfinite(xlo) || !isfinite(xhi)) return 0;
    real c0 = ceil(xlo - (real)0.5), c1 = floor(xhi - (real)0.5);
    c0 = c0 < 0 ? 0 : c0;
    c1 = c1 > (real)(width - 1) ? (real)(width - 1) : c1;
    const real n = c1 - c0 + 1;
    if (!(n > 0)) return 0;
    *c0_out = (idx)c0;
    return (idx)n;
}

/* Rows r0..r1 of triangle c (6 coordinates); r1 < r0 where it is culled. */
static inline void tri_rows(const real *c, idx height, idx width, idx *r0_out, idx *r1_out) {
    int finite = 1;
    for (idx k = 0; k < 6; ++k) finite &= isfinite(c[k]) != 0;
    *r0_out = 0;
    *r1_out = -1;
    if (!finite) return;
    const real y0 = c[1], y1 = c[3], y2 = c[5], x0 = c[0], x1 = c[2], x2 = c[4];
    real r0 = ceil(min_r(min_r(y0, y1), y2) - (real)0.5), r1 = floor(max_r(max_r(y0, y1), y2) - (real)0.5);
    r0 = r0 < 0 ? 0 : r0;
    r1 = r1 > (real)(height - 1) ? (real)(height - 1) : r1;
    if (max_r(max_r(x0, x1), x2) < (real)0.5 || min_r(min_r(x0, x1), x2) > (real)width - (real)0.5) return;
    if (!(r1 - r0 + 1 > 0)) return;
    *r0_out = (idx)r0;
    *r1_out = (idx)r1;
}

/* Pass 1: counts[0] = spans, counts[1] = samples of triangles t0 <= t < t1.
 * corners (T,3,2); ep, eq (T,3) edge start / end corners. */
void rasterize_count(idx height, idx width, idx t0, idx t1, const real *corners, const idx *ep, const idx *eq,
                     idx *counts) {
    idx spans = 0, samples = 0;
    for (idx t = t0; t < t1; ++t) {
        idx r0, r1, c0;
        tri_rows(corners + 6 * t, height, width, &r0, &r1);
        for (idx r = r0; r <= r1; ++r) {
            const idx n = row_span(corners + 6 * t, ep + 3 * t, eq + 3 * t, (real)r + (real)0.5, width, &c0);
            spans += n > 0;
            samples += n;
        }
    }
    counts[0] = spans;
    counts[1] = samples;
}

/* Upper bounds of the counts of triangles t0 <= t < t1: bounds[0] >= spans (each triangle's
 * rows), bounds[1] >= samples (its rows times its columns). A row's span lies between the
 * triangle's least and greatest corner x, to rounding: one column more on each side covers it. */
void rasterize_bound(idx height, idx width, idx t0, idx t1, const real *corners, idx *bounds) {
    idx spans = 0, samples = 0;
    for (idx t = t0; t < t1; ++t) {
        const real *c = corners + 6 * t;
        idx r0, r1;
        tri_rows(c, height, width, &r0, &r1);
        if (r1 < r0) continue;
        real lo = ceil(min_r(min_r(c[0], c[2]), c[4]) - (real)0.5) - 1;
        real hi = floor(max_r(max_r(c[0], c[2]), c[4]) - (real)0.5) + 1;
        lo = lo < 0 ? 0 : lo;
        hi = hi > (real)(width - 1) ? (real)(width - 1) : hi;
        const idx rows = r1 - r0 + 1, cols = hi >= lo ? (idx)(hi - lo) + 1 : 0;
        spans += rows;
        samples += rows * cols;
    }
    bounds[0] = spans;
    bounds[1] = samples;
}

/* Pass 2: the spans (tri, row, c0, len, start) from span index span0 and the samples
 * (span, col) from sample index sample0, for triangles t0 <= t < t1, into buffers of
 * span_cap spans and sample_cap samples. counts[0], counts[1] receive the spans and samples
 * written; returns 0, or -1 (nothing more written) where the next span would pass a capacity. */
idx rasterize_fill(idx height, idx width, idx t0, idx t1, const real *corners, const idx *ep, const idx *eq,
                   idx span0, idx sample0, idx span_cap, idx sample_cap, idx *span_tri, idx *span_row,
                   idx *span_c0, idx *span_len, idx *span_start, idx *sample_span, idx *col, idx *counts) {
    idx s = span0, k = sample0;
    for (idx t = t0; t < t1; ++t) {
        idx r0, r1, c0;
        tri_rows(corners + 6 * t, height, width, &r0, &r1);
        for (idx r = r0; r <= r1; ++r) {
            const idx n = row_span(corners + 6 * t, ep + 3 * t, eq + 3 * t, (real)r + (real)0.5, width, &c0);
            if (n <= 0) continue;
            if (s >= span_cap || k + n > sample_cap) return -1;
            span_tri[s] = t;
            span_row[s] = r;
            span_c0[s] = c0;
            span_len[s] = n;
            span_start[s] = k;
            for (idx j = 0; j < n; ++j) {
                sample_span[k + j] = s;
                col[k + j] = c0 + j;
            }
            k += n;
            ++s;
        }
    }
    counts[0] = s;
    counts[1] = k;
    return 0;
}

/* The samples whose pixel another span of the same line also covers, ascending.
 * line (R,) each span's raster line, below `lines`; count (lines * width) bytes, zero on
 * entry (used as a saturating coverage count); out (S,) receives the samples; returns how
 * many. Samples are numbered in span order (span_start ascending), so out is ascending. */
idx overlapping_fill(idx R, idx width, const idx *line, const idx *span_c0, const idx *span_len,
                     const idx *span_start, unsigned char *count, idx *out) {
    for (idx r = 0; r < R; ++r) {
        unsigned char *c = count + line[r] * width + span_c0[r];
        for (idx j = 0; j < span_len[r]; ++j) c[j] += c[j] < 2;
    }
    idx n = 0;
    for (idx r = 0; r < R; ++r) {
        const unsigned char *c = count + line[r] * width + span_c0[r];
        for (idx j = 0; j < span_len[r]; ++j)
            if (c[j] >= 2) out[n++] = span_start[r] + j;
    }
    return n;
}
