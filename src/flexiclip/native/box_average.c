/* Box averages of values at cells into a coarse grid (flexiclip.guidance.cell_pyramid), and back.
 *
 * A cell is frame * H W + row * W + column; with factor f its box is
 * (frame * h + row / f) * w + column / f on the (n, h, w) grid, h = ceil(H / f), w = ceil(W / f),
 * and its share is 1 / (the box's pixel count: f x f, less at the grid's far edges), as
 * avg_pool2d(ceil_mode=True) counts them. Values (C, P) are channel-major.
 * residual_forward / residual_backward fuse the cell prior's passes: the residual
 * r = rgb - target, its squared norm, the squared norm of rgb - ref (the flow term) and the box
 * averages of r into every coarse level, in one walk over the cells; the backward is one walk
 * too. Sums are accumulated in double.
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
 * backward set, the gradient (values[c, p] += coarse[c, box(p)] share(p)). */
static void box_walk(idx P, idx C, idx H, idx W, idx f, idx h, idx w, idx cstride, const idx *cells,
                     real *values, real *coarse, int backward) {
    Walk k;
    if (walk_init(&k, H, W, f, h, w))
        for (idx p = 0; p < P; ++p) {
            idx box;
            real share;
            walk_to(&k, cells[p], &box, &share);
            for (idx c = 0; c < C; ++c) {
                if (backward)
                    values[c * P + p] += coarse[c * cstride + box] * share;
                else
                    coarse[c * cstride + box] += values[c * P + p] * share;
            }
        }
    walk_free(&k);
}

/* coarse (C, n h w), zero on entry: coarse[c, box(p)] += values[c, p] * share(p) */
void box_forward(idx P, idx C, idx H, idx W, idx f, idx h, idx w, idx cstride, const idx *cells,
                 const real *values, real *coarse) {
    box_walk(P, C, H, W, f, h, w, cstride, cells, (real *)values, coarse, 0);
}

/* d_values (C, P) += share(p) * d_coarse[c, box(p)] */
void box_backward(idx P, idx C, idx H, idx W, idx f, idx h, idx w, idx cstride, const idx *cells,
                  const real *d_coarse, real *d_values) {
    box_walk(P, C, H, W, f, h, w, cstride, cells, d_values, (real *)d_coarse, 1);
}

/* Coarse levels of residual_forward at most (the prior uses two or three). */
#define MAX_LEVELS 8

static int walks_init(Walk *walks, idx L, idx H, idx W, const idx *factors) {
    idx made = 0;
    for (; made < L; ++made) {
        const idx f = factors[made];
        if (!walk_init(&walks[made], H, W, f, (H + f - 1) / f, (W + f - 1) / f)) break;
    }
    if (made == L) return 1;
    for (idx l = 0; l <= made && l < L; ++l) walk_free(&walks[l]);
    return 0;
}

/* r = rgb - target (C, P) at ascending cells. sums[0] = sum r^2, sums[1] = sum (rgb - ref)^2
 * (ref NULL: 0), and for each of the L coarse levels (factor factors[l]; coarse[l] a (C, cstrides[l])
 * buffer, zero on entry, addresses as int64) coarse[l][c, box(p)] += r[c, p] share(p).
 * Returns 0 when a buffer could not be allocated (nothing is summed then), else 1. */
int residual_forward(idx P, idx C, idx H, idx W, idx L, const idx *factors, const idx *cstrides,
                     const idx *coarse_addr, const idx *cells, const real *rgb, const real *target,
                     const real *ref, double *sums) {
    Walk walks[MAX_LEVELS];
    real *coarse[MAX_LEVELS];
    if (L > MAX_LEVELS || !walks_init(walks, L, H, W, factors)) return 0;
    for (idx l = 0; l < L; ++l) coarse[l] = (real *)(intptr_t)coarse_addr[l];
    double s_res = 0, s_flow = 0;
    for (idx p = 0; p < P; ++p) {
        idx box[MAX_LEVELS];
        real share[MAX_LEVELS];
        for (idx l = 0; l < L; ++l) walk_to(&walks[l], cells[p], &box[l], &share[l]);
        for (idx c = 0; c < C; ++c) {
            const real x = rgb[c * P + p], r = x - target[c * P + p];
            s_res += (double)r * r;
            if (ref) {
                const real d = x - ref[c * P + p];
                s_flow += (double)d * d;
            }
            for (idx l = 0; l < L; ++l) coarse[l][c * cstrides[l] + box[l]] += r * share[l];
        }
    }
    for (idx l = 0; l < L; ++l) walk_free(&walks[l]);
    sums[0] = s_res;
    sums[1] = s_flow;
    return 1;
}

/* The gradient of rgb (C, P), written: 2 g_res r + 2 g_flow (rgb - ref) + sum_l share_l(p)
 * d_coarse[l][c, box_l(p)] (d_coarse addresses as int64, each (C, cstrides[l])). Returns 0 when
 * a buffer could not be allocated, else 1. */
int residual_backward(idx P, idx C, idx H, idx W, idx L, const idx *factors, const idx *cstrides,
                      const idx *d_coarse_addr, const idx *cells, const real *rgb, const real *target,
                      const real *ref, real g_res, real g_flow, real *d_rgb) {
    Walk walks[MAX_LEVELS];
    const real *d_coarse[MAX_LEVELS];
    if (L > MAX_LEVELS || !walks_init(walks, L, H, W, factors)) return 0;
    for (idx l = 0; l < L; ++l) d_coarse[l] = (const real *)(intptr_t)d_coarse_addr[l];
    const real two_res = 2 * g_res, two_flow = 2 * g_flow;
    for (idx p = 0; p < P; ++p) {
        idx box[MAX_LEVELS];
        real share[MAX_LEVELS];
        for (idx l = 0; l < L; ++l) walk_to(&walks[l], cells[p], &box[l], &share[l]);
        for (idx c = 0; c < C; ++c) {
            const real x = rgb[c * P + p];
            real g = two_res * (x - target[c * P + p]);
            if (ref) g += two_flow * (x - ref[c * P + p]);
            for (idx l = 0; l < L; ++l) g += d_coarse[l][c * cstrides[l] + box[l]] * share[l];
            d_rgb[c * P + p] = g;
        }
    }
    for (idx l = 0; l < L; ++l) walk_free(&walks[l]);
    return 1;
}
