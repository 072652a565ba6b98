"""Uniform-grid neighbour search, rebuilt every step (counting sort by cell).

Steps (all on ``ti.cpu`` too): count particles per cell with atomics, an exclusive
prefix sum written by hand (Taichi's ``PrefixSumExecutor`` is GPU-only), a scatter
into cell order, a stable insertion sort by ``pid`` inside each cell (so that the
order, and every floating-point sum over neighbours, is deterministic), and a
reorder of the particle fields.

Cells are half a kernel support wide along axis 0 and one support along the others
(h x 2h for support 2h), numbered with axis 0 fastest. The cells a particle's
neighbours can sit in are then rows of 5 consecutive cells along axis 0, and each row
is one contiguous range of sorted particles: 3 ranges in 2D, 9 in 3D. Narrow cells
scan 5/6 of the area that square cells would (30 h^2 instead of 36 h^2 in 2D), and
walking whole rows removes the per-cell loop overhead. Periodic axes wrap with a
shift vector (a row that wraps along axis 0 splits into up to three ranges).
"""

import math

import taichi as ti

from .particles import Particles

SCAN_BLOCK = 1024  # cells per block of the two-level prefix sum
ROW_REACH = 2  # cells along axis 0 on either side of a particle's own (cells are support/2)


@ti.data_oriented
class Grid:
    """Cells of size >= ``support`` covering ``[lower, upper]``."""

    def __init__(
        self,
        particles: Particles,
        lower: tuple[float, ...],
        upper: tuple[float, ...],
        support: float,
        periodic: tuple[bool, ...],
    ) -> None:
        dim = particles.dim
        self.ps, self.dim = particles, dim
        width = [support / ROW_REACH] + [support] * (dim - 1)
        self.shape = tuple(max(1, int((upper[a] - lower[a]) / width[a])) for a in range(dim))
        for a in range(dim):
            if periodic[a] and (upper[a] - lower[a]) < 3 * support:
                raise ValueError(f"periodic axis {a} must be at least 3 kernel supports long")
        self.lower = tuple(float(v) for v in lower)
        self.length = tuple(float(upper[a] - lower[a]) for a in range(dim))
        self.size = tuple(self.length[a] / self.shape[a] for a in range(dim))
        self.periodic = tuple(bool(p) for p in periodic)
        self.n_rows = 3 ** (dim - 1)  # stencil rows (row_range)
        self.support2 = float(support) ** 2
        self.n_cells = math.prod(self.shape)
        self.n_blocks = (self.n_cells + SCAN_BLOCK - 1) // SCAN_BLOCK
        self.count = ti.field(ti.i32, self.n_cells)  # particles in each cell
        self.start = ti.field(ti.i32, self.n_cells)  # first sorted index of each cell
        self._fill = ti.field(ti.i32, self.n_cells)
        self._block = ti.field(ti.i32, self.n_blocks)
        self._cell = ti.field(ti.i32, particles.n)
        self.order = ti.field(ti.i32, particles.n)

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
    def sort(self):
        """Counting sort by cell into ``order`` (stable by pid inside each cell)."""
        ps = self.ps
        for c in range(self.n_cells):
            self.count[c] = 0
            self._fill[c] = 0
        for i in range(ps.n):
            c = self.flat(self.cell_of(ps.x[i]))
            self._cell[i] = c
            ti.atomic_add(self.count[c], 1)
        # exclusive prefix sum in two levels: block sums, serial scan of blocks, fill
        for b in range(self.n_blocks):
            s = 0
            for c in range(b * SCAN_BLOCK, ti.min((b + 1) * SCAN_BLOCK, self.n_cells)):
                s += self.count[c]
            self._block[b] = s
        acc = 0
        ti.loop_config(serialize=True)
        for b in range(self.n_blocks):
            s = self._block[b]
            self._block[b] = acc
            acc += s
        for b in range(self.n_blocks):
            s = self._block[b]
            for c in range(b * SCAN_BLOCK, ti.min((b + 1) * SCAN_BLOCK, self.n_cells)):
                self.start[c] = s
                s += self.count[c]
        for i in range(ps.n):
            c = self._cell[i]
            self.order[self.start[c] + ti.atomic_add(self._fill[c], 1)] = i
        # stable order inside each cell: insertion sort by original id
        for c in range(self.n_cells):
            s0 = self.start[c]
            for k in range(s0 + 1, s0 + self.count[c]):
                item = self.order[k]
                key = ps.pid[item]
                m = k - 1
                while m >= s0 and ps.pid[self.order[m]] > key:
                    self.order[m + 1] = self.order[m]
                    m -= 1
                self.order[m + 1] = item

    @ti.func
    def rebuild_stage(self):
        """Sort particles by cell and reorder the particle fields."""
        self.sort()
        self.ps.permute(self.order)

    @ti.kernel
    def rebuild(self):
        """:meth:`rebuild_stage` as a kernel of its own."""
        self.rebuild_stage()

    @ti.func
    def row_range(self, ci, s, part):
        """Sorted-index range [j0, j1) and periodic shift of stencil row ``s`` around cell ci.

        Rows are numbered 0 .. ``n_rows`` - 1. Each spans cells ci[0] +- ROW_REACH along
        axis 0 and offsets axes 1..d-1 by -1, 0 or +1. ``part`` 0 is the row's in-grid
        stretch; on a periodic axis 0, parts 1 and 2 are the stretches that wrap past the
        low and the high end (empty unless the row crosses that end).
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
            j0 = self.start[self.flat(cj)]
            cj[0] = hi
            c = self.flat(cj)
            j1 = self.start[c] + self.count[c]
        return j0, j1, shift

    @ti.func
    def for_each_neighbour(self, i, task: ti.template(), acc: ti.template()):
        """Call ``task(i, j, rij, r, acc)`` for every j within the support of i (i included).

        ``rij = x_i - x_j`` uses the nearest periodic image. The stencil is walked as
        contiguous row ranges of the sorted particles (:meth:`row_range`).
        """
        ps = self.ps
        xi = ps.x[i]
        ci = self.cell_of(xi)
        parts = 1
        if ti.static(self.periodic[0]):
            if ci[0] < ROW_REACH or ci[0] >= self.shape[0] - ROW_REACH:
                parts = 3  # the rows wrap around axis 0
        for s in range(self.n_rows):
            for part in range(parts):
                j0, j1, shift = self.row_range(ci, s, part)
                for j in range(j0, j1):
                    rij = xi - ps.x[j] - shift
                    r2 = rij.norm_sqr()
                    if r2 < self.support2:
                        task(i, j, rij, ti.sqrt(r2), acc)
