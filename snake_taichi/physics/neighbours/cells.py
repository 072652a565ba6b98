"""Cell geometry of the neighbour grid: a position's cell, sort keys, stencil rows.

Cells are r_l/2 wide along axis 0 and r_l along the others (for r_l = 2h: h x 2h),
numbered with axis 0 fastest. The cells a particle's neighbours can sit in are then
rows of 5 consecutive cells along axis 0, and each row is one contiguous range of
sorted particles: 3 ranges in 2D, 9 in 3D. Narrow cells scan 5/6 of the area that
square cells would, and walking whole rows removes the per-cell loop overhead.
Periodic axes wrap the stencil (a row that wraps along axis 0 splits into up to three
ranges). The list build measures a pair with its row's periodic shift; the pair
loops, run after particles may have wrapped, use the nearest periodic image.

The sort key is the cell and the layer: fluid particles first (layer 0), then walls
and boundary particles (layer 1), each layer in cell order.
"""

import taichi as ti

ROW_REACH = 2  # cells along axis 0 on either side of a particle's own (cells are r_l/2)


class CellIndex:
    """Mixin of :class:`~snake_taichi.physics.neighbours.grid.Grid`: cell arithmetic."""

    @ti.func
    def cell_of(self, x):
        """Integer cell coordinates of position x (clamped into the grid)."""
        c = ti.Vector.zero(ti.i32, self.dim)
        for a in ti.static(range(self.dim)):
            ca = ti.cast(ti.floor((x[a] - self.lower[a]) / self.size[a]), ti.i32)
            c[a] = ti.math.clamp(ca, 0, self.shape[a] - 1)
        return c

    @ti.func
    def flat(self, c) -> ti.i32:
        """Row-major cell index, axis 0 fastest."""
        idx = c[self.dim - 1]
        for a in ti.static(range(self.dim - 2, -1, -1)):
            idx = idx * self.shape[a] + c[a]
        return idx

    @ti.func
    def key(self, cell, layer) -> ti.i32:
        """Sort key of a flat cell index in ``layer`` (0: fluid, 1: walls and boundaries)."""
        return layer * self.n_cells + cell

    @ti.func
    def row_range(self, ci, s, part, layer):
        """Sorted-index range [j0, j1) of stencil row ``s`` around cell ci in ``layer``
        (0: fluid, 1: walls and boundary particles).

        Rows are numbered 0 .. ``n_rows`` - 1. Each spans cells ci[0] +- ROW_REACH along
        axis 0 and offsets axes 1..d-1 by -1, 0 or +1 (wrapped on periodic axes). ``part``
        0 is the row's in-grid stretch; on a periodic axis 0, parts 1 and 2 are the
        stretches that wrap past the low and the high end (empty unless the row crosses
        that end). ``shift`` is the row's periodic image offset: x_i - x_j - shift is
        the pair vector while the particles sit in the cells they were sorted into.
        """
        code = s
        cj = ci
        shift = ti.Vector.zero(ti.f32, self.dim)
        ok = True
        for a in ti.static(range(1, self.dim)):
            cj[a] = ci[a] + code % 3 - 1
            code //= 3
            if ti.static(self.periodic[a]):
                if cj[a] < 0:
                    cj[a] += self.shape[a]
                    shift[a] = -self.length[a]
                elif cj[a] >= self.shape[a]:
                    cj[a] -= self.shape[a]
                    shift[a] = self.length[a]
            elif cj[a] < 0 or cj[a] >= self.shape[a]:
                ok = False
        lo, hi = ci[0] - ROW_REACH, ci[0] + ROW_REACH
        n0 = self.shape[0]
        if part == 0:
            lo, hi = ti.max(lo, 0), ti.min(hi, n0 - 1)
        elif part == 1:
            lo, hi = lo + n0, n0 - 1
            shift[0] = -self.length[0]
        else:
            lo, hi = 0, hi - n0
            shift[0] = self.length[0]
        j0, j1 = 0, 0
        if ok and lo <= hi:
            cj[0] = lo
            j0 = self.start[self.key(self.flat(cj), layer)]
            cj[0] = hi
            c = self.key(self.flat(cj), layer)
            j1 = self.start[c] + self.count[c]
        return j0, j1, shift

    @ti.func
    def n_parts(self, ci):
        """Stretches per stencil row: 3 where the rows wrap around a periodic axis 0."""
        parts = 1
        if ti.static(self.periodic[0]):
            if ci[0] < ROW_REACH or ci[0] >= self.shape[0] - ROW_REACH:
                parts = 3
        return parts
