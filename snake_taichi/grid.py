"""Uniform-grid neighbour search, rebuilt every step (counting sort by cell).

Steps (all on ``ti.cpu`` too): count particles per cell with atomics, an exclusive
prefix sum written by hand (Taichi's ``PrefixSumExecutor`` is GPU-only), a scatter
into cell order, a stable insertion sort by ``pid`` inside each cell (so that the
order, and every floating-point sum over neighbours, is deterministic), and a
reorder of the particle fields. Each cell's ``start`` and ``count`` are stored
explicitly. Cells are at least one kernel support wide, so a particle's neighbours
lie in the 3^d cells around its own; periodic axes wrap with a shift vector.
"""

import math

import taichi as ti

from .particles import Particles

SCAN_BLOCK = 1024  # cells per block of the two-level prefix sum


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
        self.shape = tuple(max(1, int((upper[a] - lower[a]) / support)) for a in range(dim))
        for a in range(dim):
            if periodic[a] and self.shape[a] < 3:
                raise ValueError(f"periodic axis {a} must be at least 3 kernel supports long")
        self.lower = tuple(float(v) for v in lower)
        self.length = tuple(float(upper[a] - lower[a]) for a in range(dim))
        self.size = tuple(self.length[a] / self.shape[a] for a in range(dim))
        self.periodic = tuple(bool(p) for p in periodic)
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
    def for_each_neighbour(self, i, task: ti.template(), acc: ti.template()):
        """Call ``task(i, j, rij, r, acc)`` for every j within the support of i (i included).

        ``rij = x_i - x_j`` uses the nearest periodic image.
        """
        ps = self.ps
        xi = ps.x[i]
        ci = self.cell_of(xi)
        for off in ti.grouped(ti.ndrange(*([(-1, 2)] * self.dim))):  # not unrolled: compile time
            cj = ci + off
            shift = ti.Vector.zero(ti.f32, self.dim)
            ok = True
            for a in ti.static(range(self.dim)):
                if ti.static(self.periodic[a]):
                    if cj[a] < 0:
                        cj[a] += self.shape[a]
                        shift[a] = -self.length[a]
                    elif cj[a] >= self.shape[a]:
                        cj[a] -= self.shape[a]
                        shift[a] = self.length[a]
                elif cj[a] < 0 or cj[a] >= self.shape[a]:
                    ok = False
            if ok:
                c = self.flat(cj)
                for j in range(self.start[c], self.start[c] + self.count[c]):
                    rij = xi - ps.x[j] - shift
                    r2 = rij.norm_sqr()
                    if r2 < self.support2:
                        task(i, j, rij, ti.sqrt(r2), acc)
