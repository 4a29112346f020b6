/* Box averages of values at cells into a coarse grid (flexiclip.guidance.cell_pyramid), and back.
 *
 * A cell is frame * H W + row * W + column; with factor f its box is
 * (frame * h + row / f) * w + column / f on the (n, h, w) grid, h = ceil(H / f), w = ceil(W / f),
 * and its share is 1 / (the box's pixel count: f x f, less at the grid's far edges), as
 * avg_pool2d(ceil_mode=True) counts them. Values (C, P) are channel-major.
 * residual_forward / residual_backward fuse the cell prior's passes: the residual
 * r = rgb - target (the target read from the whole video at the cells) and both squared norms (of r, and of rgb - ref: the flow term) in one vector
 * pass, then the box walks of every coarse level; the backward writes the norms' gradient in
 * one pass and the walks add the levels' into it (no zeroed buffers, no sums of gradients).
 * Squared sums run in float lanes added into double every few thousand values.
 * Built with -Dreal=float or -Dreal=double.
 */
#include <stdint.h>

#ifndef real
#define real float
#endif

typedef int64_t idx;

#include <stdlib.h>

/* Walks the cells in order without integer divisions (one each would cost more than the
 * rest of the work): cells are ascending (CellFrames.cells are), so the row and frame only
 * move forward; a cell below the current row (unsorted input) is placed by division. */
typedef struct {
    idx H, W, f, h, w, frame, row, row_start, box_row, rows_in_box;
    idx *box_col;   /* (W,) column -> box column */
    real *col_share; /* (W,) 1 / (box columns' pixel count) */
} Walk;

static void walk_row(Walk *k) {
    k->box_row = k->row / k->f;
    const idx left = k->H - k->box_row * k->f;
    k->rows_in_box = left < k->f ? left : k->f;
}

static int walk_init(Walk *k, idx H, idx W, idx f, idx h, idx w) {
    k->H = H; k->W = W; k->f = f; k->h = h; k->w = w;
    k->frame = 0; k->row = 0; k->row_start = 0;
    k->box_col = malloc((size_t)W * sizeof(idx));
    k->col_share = malloc((size_t)W * sizeof(real));
    if (!k->box_col || !k->col_share) return 0;
    for (idx c = 0; c < W; ++c) {
        const idx bc = c / f, left = W - bc * f;
        k->box_col[c] = bc;
        k->col_share[c] = (real)(left < f ? left : f);
    }
    walk_row(k);
    return 1;
}

static void walk_free(Walk *k) {
    free(k->box_col);
    free(k->col_share);
}

static inline void walk_to(Walk *k, idx cell, idx *box, real *share) {
    if (cell < k->row_start) { /* not ascending: place it directly */
        k->frame = cell / (k->H * k->W);
        k->row = (cell - k->frame * k->H * k->W) / k->W;
        k->row_start = cell - (cell - k->frame * k->H * k->W) % k->W;
        walk_row(k);
    }
    while (cell >= k->row_start + k->W) {
        k->row_start += k->W;
        if (++k->row == k->H) {
            k->row = 0;
            ++k->frame;
        }
        walk_row(k);
    }
    const idx col = cell - k->row_start;
    *box = (k->frame * k->h + k->box_row) * k->w + k->box_col[col];
    *share = (real)1 / ((real)k->rows_in_box * k->col_share[col]);
}

/* One walk over the cells: forward (coarse[c, box(p)] += values[c, p] share(p)) or, with
 * backward set, the gradient (values[c, p] += coarse[c, box(p)] share(p)). Returns 0 when a
 * cell lies outside the n H W video (the walk stops there, before touching it) or a table
 * could not be allocated, else 1. */
static int box_walk(idx P, idx C, idx H, idx W, idx f, idx h, idx w, idx cstride, const idx *cells,
                    real *values, real *coarse, int backward) {
    Walk k;
    const idx T = cstride / (h * w) * H * W; /* the video's cells: cstride is n h w */
    int ok = walk_init(&k, H, W, f, h, w);
    if (ok)
        for (idx p = 0; p < P; ++p) {
            idx box;
            real share;
            if ((uint64_t)cells[p] >= (uint64_t)T) { ok = 0; break; }
            walk_to(&k, cells[p], &box, &share);
            for (idx c = 0; c < C; ++c) {
                if (backward)
                    values[c * P + p] += coarse[c * cstride + box] * share;
                else
                    coarse[c * cstride + box] += values[c * P + p] * share;
            }
        }
    walk_free(&k);
    return ok;
}

/* coarse (C, n h w), zero on entry: coarse[c, box(p)] += values[c, p] * share(p) */
int box_forward(idx P, idx C, idx H, idx W, idx f, idx h, idx w, idx cstride, const idx *cells,
                const real *values, real *coarse) {
    return box_walk(P, C, H, W, f, h, w, cstride, cells, (real *)values, coarse, 0);
}

/* d_values (C, P) += share(p) * d_coarse[c, box(p)] */
int box_backward(idx P, idx C, idx H, idx W, idx f, idx h, idx w, idx cstride, const idx *cells,
                 const real *d_coarse, real *d_values) {
    return box_walk(P, C, H, W, f, h, w, cstride, cells, d_values, (real *)d_coarse, 1);
}

/* Lanes of the squared sums: independent float accumulators the compiler keeps in vector
 * registers, added into double every BLOCK values (so no float sum runs long). */
#define LANES 16
#define BLOCK 4096

/* sum over p of (a[p] - b[p])^2, (P,) rows; a, b must not alias. */
static double squared_distance(idx P, const real *restrict a, const real *restrict b) {
    double total = 0;
    for (idx start = 0; start < P; start += BLOCK) {
        const idx stop = start + BLOCK < P ? start + BLOCK : P;
        real lane[LANES] = {0};
        idx p = start;
        for (; p + LANES <= stop; p += LANES)
            for (int j = 0; j < LANES; ++j) {
                const real d = a[p + j] - b[p + j];
                lane[j] += d * d;
            }
        for (; p < stop; ++p) {
            const real d = a[p] - b[p];
            lane[0] += d * d;
        }
        for (int j = 0; j < LANES; ++j) total += lane[j];
    }
    return total;
}

/* box_walk for each of the L coarse levels (factor factors[l], its (C, cstrides[l]) buffer at the
 * int64 address addr[l]); 0 as soon as one walk fails, else 1. */
static int walk_levels(idx P, idx C, idx H, idx W, idx L, const idx *factors, const idx *cstrides,
                       const idx *addr, const idx *cells, real *values, int backward) {
    for (idx l = 0; l < L; ++l) {
        const idx f = factors[l];
        if (!box_walk(P, C, H, W, f, (H + f - 1) / f, (W + f - 1) / f, cstrides[l], cells, values,
                      (real *)(intptr_t)addr[l], backward))
            return 0;
    }
    return 1;
}

/* sum over p of a[p]^2 */
static double squared_sum(idx P, const real *restrict a) {
    double total = 0;
    for (idx start = 0; start < P; start += BLOCK) {
        const idx stop = start + BLOCK < P ? start + BLOCK : P;
        real lane[LANES] = {0};
        idx p = start;
        for (; p + LANES <= stop; p += LANES)
            for (int j = 0; j < LANES; ++j) lane[j] += a[p + j] * a[p + j];
        for (; p < stop; ++p) lane[0] += a[p] * a[p];
        for (int j = 0; j < LANES; ++j) total += lane[j];
    }
    return total;
}

/* r = rgb - target at the cells, written to residual ((C, P)): target is the whole video,
 * channel-major (C, T), read at cells[p]. sums[0] = sum r^2 and sums[1] = sum (rgb - ref)^2 (ref
 * NULL: 0); then for each of the L coarse levels (factor factors[l]; coarse[l] a (C, cstrides[l])
 * buffer, zero on entry, addresses as int64) the box averages of r, as box_forward. Returns 0
 * when a cell lies outside the video (then nothing is touched) or a walk's table could not
 * be allocated, else 1. */
int residual_forward(idx P, idx C, idx H, idx W, idx L, const idx *factors, const idx *cstrides,
                     const idx *coarse_addr, const idx *cells, const real *restrict rgb, idx T,
                     const real *restrict target, const real *restrict ref, real *restrict residual,
                     double *sums) {
    /* every cell must lie in the video (T = n H W cells): nothing is read or written otherwise */
    int outside = 0;
    for (idx p = 0; p < P; ++p) outside |= (uint64_t)cells[p] >= (uint64_t)T;
    if (outside) return 0;
    double s_res = 0, s_flow = 0;
    for (idx c = 0; c < C; ++c) {
        const real *x = rgb + c * P, *t = target + c * T;
        real *r = residual + c * P;
        for (idx p = 0; p < P; ++p) r[p] = x[p] - t[cells[p]];
        s_res += squared_sum(P, r);
        if (ref) s_flow += squared_distance(P, x, ref + c * P);
    }
    sums[0] = s_res;
    sums[1] = s_flow;
    return walk_levels(P, C, H, W, L, factors, cstrides, coarse_addr, cells, residual, 0);
}

/* The gradient of rgb (C, P), written: 2 g_res residual + 2 g_flow (rgb - ref), then for each
 * coarse level d_rgb[c, p] += share_l(p) d_coarse[l][c, box_l(p)] (addresses as int64, each
 * (C, cstrides[l])), as box_backward. Returns 0 as box_walk does, else 1. */
int residual_backward(idx P, idx C, idx H, idx W, idx L, const idx *factors, const idx *cstrides,
                      const idx *d_coarse_addr, const idx *cells, const real *restrict rgb,
                      const real *restrict residual, const real *restrict ref, real g_res, real g_flow,
                      real *restrict d_rgb) {
    const real two_res = 2 * g_res, two_flow = 2 * g_flow;
    for (idx c = 0; c < C; ++c) {
        const real *x = rgb + c * P, *r = residual + c * P;
        real *d = d_rgb + c * P;
        if (ref) {
            const real *q = ref + c * P;
            for (idx p = 0; p < P; ++p) d[p] = two_res * r[p] + two_flow * (x[p] - q[p]);
        } else {
            for (idx p = 0; p < P; ++p) d[p] = two_res * r[p];
        }
    }
    return walk_levels(P, C, H, W, L, factors, cstrides, d_coarse_addr, cells, d_rgb, 1);
}
