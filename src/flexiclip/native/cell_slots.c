/* Output cells of the renderer's samples, and their slots among the touched cells
 * (flexiclip.render.cell_frames): integer work, identical to the torch code's.
 *
 * A cell is frame * H W + row * W + column of an (N, H, W) video; a sample of span r
 * (triangle tri of frame tri / Fa, sample row `row`, column c0 + j) lies in cell
 * (frame H + row / ss) W + (c0 + j) / ss.
 */
#include <stdint.h>

typedef int64_t idx;

/* target (S,): each sample's cell. */
void sample_cells(idx R, idx Fa, idx H, idx W, idx ss, const idx *span_tri, const idx *span_row,
                  const idx *span_c0, const idx *span_len, const idx *span_start, idx *target) {
    for (idx r = 0; r < R; ++r) {
        const idx frame = span_tri[r] / Fa, base = (frame * H + span_row[r] / ss) * W;
        idx *t = target + span_start[r];
        for (idx j = 0; j < span_len[r]; ++j) t[j] = base + (span_c0[r] + j) / ss;
    }
}

/* position (num_cells,) int32, zero on entry: becomes the count of marked cells <= c (so
 * slot + 1 at a marked cell), marked = some target or keep entry; cells (capacity S + K)
 * receives the marked cells, ascending; returns their number P. */
idx mark_slots(idx S, const idx *target, idx K, const idx *keep, idx num_cells, int32_t *position, idx *cells) {
    for (idx s = 0; s < S; ++s) position[target[s]] = 1;
    for (idx k = 0; k < K; ++k) position[keep[k]] = 1;
    idx count = 0;
    for (idx c = 0; c < num_cells; ++c) {
        if (position[c]) cells[count++] = c;
        position[c] = (int32_t)count;
    }
    return count;
}

/* base (S,) = position[target] - 1: each sample's slot. */
void sample_slots(idx S, const idx *target, const int32_t *position, idx *base) {
    for (idx s = 0; s < S; ++s) base[s] = (idx)position[target[s]] - 1;
}
