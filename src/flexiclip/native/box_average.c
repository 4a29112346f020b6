/* Box averages of values at cells into a coarse grid (flexiclip.guidance.cell_pyramid), and back.
 *
 * A cell is frame * H W + row * W + column; with factor f its box is
 * (frame * h + row / f) * w + column / f on the (n, h, w) grid, h = ceil(H / f), w = ceil(W / f),
 * and its share is 1 / (the box's pixel count: f x f, less at the grid's far edges), as
 * avg_pool2d(ceil_mode=True) counts them. Values (C, P) are channel-major.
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
