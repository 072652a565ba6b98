"""Counting sort of the particles by (layer, cell), with a prefix sum written by hand.

Count particles per cell with atomics, an exclusive prefix sum in two levels
(Taichi's ``PrefixSumExecutor`` is GPU-only), a scatter into cell order, then a
stable insertion sort by ``pid`` inside each cell, so that the order, and every
floating-point sum over neighbours, is deterministic.
"""

import taichi as ti

from ...setup.kinds import FLUID

SCAN_BLOCK = 1024  # cells per block of the two-level prefix sum


class CellSort:
    """Mixin of :class:`~snake_taichi.physics.neighbours.grid.Grid`: the sort."""

    @ti.func
    def sort(self, x: ti.template()):
        """Counting sort of positions ``x`` by layer and cell into ``order`` (stable by
        pid in a cell)."""
        ps = self.ps
        for c in range(self.n_keys):
            self.count[c] = 0
            self._fill[c] = 0
        for i in range(ps.n):
            c = self.key(self.flat(self.cell_of(x[i])), ti.select(ps.kind[i] == FLUID, 0, 1))
            self._cell[i] = c
            ti.atomic_add(self.count[c], 1)
        # exclusive prefix sum in two levels: block sums, serial scan of blocks, fill
        for b in range(self.n_blocks):
            s = 0
            for c in range(b * SCAN_BLOCK, ti.min((b + 1) * SCAN_BLOCK, self.n_keys)):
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
            for c in range(b * SCAN_BLOCK, ti.min((b + 1) * SCAN_BLOCK, self.n_keys)):
                self.start[c] = s
                s += self.count[c]
        for i in range(ps.n):
            c = self._cell[i]
            self.order[self.start[c] + ti.atomic_add(self._fill[c], 1)] = i
        # stable order inside each cell: insertion sort by original id
        for c in range(self.n_keys):
            s0 = self.start[c]
            for k in range(s0 + 1, s0 + self.count[c]):
                item = self.order[k]
                key = ps.pid[item]
                m = k - 1
                while m >= s0 and ps.pid[self.order[m]] > key:
                    self.order[m + 1] = self.order[m]
                    m -= 1
                self.order[m + 1] = item
