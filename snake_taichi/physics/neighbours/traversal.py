"""Pair traversal: a per-pair task template called for every neighbour in a list.

A task is ``task(i, j, nb, rij, r, acc, fluid_j)``: ``nb`` a dict of j's fields,
``rij = x_i - x_j`` with the nearest periodic image, ``acc`` i's accumulator and
``fluid_j`` (static) whether j is known to be fluid. A particle whose list
overflowed walks the cells instead (:meth:`Traversal.walk`). On the CPU the
heavier passes read staged local copies of their neighbours' fields
(:meth:`Traversal.for_each_neighbour_staged`).
"""

import taichi as ti

from ...setup.kinds import FLUID

HEAVY_LANES = 8  # a staged pair-force loop runs in multiples of this (one vector iteration)
LIGHT_LANES = 32  # a staged kernel-sum loop: 8 lanes, interleaved 4 times


def _absent(value) -> bool:
    """Whether an optional template argument was left out (Taichi scope has no ``is``)."""
    return value is None


class Traversal:
    """Mixin of :class:`~snake_taichi.physics.neighbours.grid.Grid`: the pair loops."""

    @ti.func
    def walks(self, i):
        """Whether i's list overflowed at the rebuild, so that its loops walk the cells."""
        return self.n_nbr[i] + self.n_other[i] > self.cap

    @ti.func
    def walk(
        self,
        i,
        task: ti.template(),
        acc: ti.template(),
        names: ti.template(),
        target: ti.template() = None,
    ):
        """Call ``task(i, j, nb, rij, r, acc, False)`` for the j within r_l of i that its
        list would hold, walking the cells (the fluid layer's, and for a fluid particle
        the other layer's too); ``nb``: j's fields ``names``. Given a ``target`` (for
        :meth:`for_each_pair_staged`), only the fluid pairs i owns (:meth:`owns`) and
        the other layer: the task's return, j's share, goes into ``target[j]``.

        ``rij = x_i - x_j`` uses the nearest periodic image. Between rebuilds the cells
        hold the particles where they were at the rebuild; every j within the kernel
        support of i now was within support + skin * support / 2 < r_l of x_i then, so
        the stencil around i's current cell still finds it. One call of the task (kind
        read) serves both layers: fewer inlined copies to compile for a rare path.
        """
        ps = self.ps
        xi = ps.x[i]
        ci = self.cell_of(xi)
        for layer in range(ti.select(ps.kind[i] == FLUID, 2, 1)):
            for s in range(self.n_rows):
                for part in range(self.n_parts(ci)):
                    j0, j1, _ = self.row_range(ci, s, part, layer)
                    for j in range(j0, j1):
                        rij = self.box.nearest_image(xi - ps.x[j])  # particles may have wrapped
                        r2 = rij.norm_sqr()
                        keep = r2 < self.reach2
                        if ti.static(not _absent(target)):
                            if layer == 0 and not self.owns(i, j):
                                keep = False
                        if keep:
                            nb = {name: self.source[name][j] for name in ti.static(names)}
                            if ti.static(_absent(target)):
                                task(i, j, nb, rij, ti.sqrt(r2), acc, False)
                            else:
                                share = task(i, j, nb, rij, ti.sqrt(r2), acc, False)
                                if layer == 0 and j != i:
                                    target[j] = target[j] + share

    @ti.func
    def for_each_neighbour(self, i, task: ti.template(), acc: ti.template(), names: ti.template()):
        """Call ``task(i, j, nb, rij, r, acc, fluid_j)`` for every j in i's list (i
        included), ``nb`` a dict of j's fields ``names`` (of :attr:`source`).

        The list holds every particle within the kernel support of i and some up to
        r_l away: tasks must vanish beyond the support, as kernel-weighted sums do.
        ``rij = x_i - x_j`` uses the nearest periodic image. ``fluid_j`` is static: True
        over the fluid neighbours, whose kind and mass a task may take as known rather
        than gather, False where the task must read them: over the others (walls and
        boundary particles, which only a fluid particle's list holds), and over every
        neighbour of a particle that walks the cells. LLVM vectorises the fluid loop
        (no branch) and the walk of a particle whose list overflowed (its test of r
        if-converted), 8 neighbours at a time, gathered. The loop over the others (a
        few entries, mostly none) stays scalar: vectorised, it ran no faster and only
        added code for the JIT to compile at every start (the HD snake's force
        kernel: 16% of its IR).
        """
        self._list_loops(i, task, acc, names, False)

    @ti.func
    def for_each_neighbour_staged(
        self,
        i,
        task: ti.template(),
        acc: ti.template(),
        names: ti.template(),
        lanes: ti.template(),
    ):
        """:meth:`for_each_neighbour` for a pass whose gathers dominate.

        Staged (CPU): a scalar loop first copies the fluid neighbours' x and fields
        ``names``, in list order, into arrays local to i's iteration (on the thread's
        stack), then the task loop reads them there with contiguous vector loads, and
        j from the list itself (past the list, in the padding: a stale entry). On
        the 2-core development machine a vector loop gathering 4 fields took 17 cycles
        per entry, a scalar one 6. The copies are padded to a multiple of ``lanes``
        entries (i's own fields, at r_l: beyond the support), so that the task loop
        runs whole vector iterations: ``HEAVY_LANES`` for a pair force, ``LIGHT_LANES``
        for a kernel sum (LLVM interleaves a light loop 4 times). Not staged (GPU
        backends), the loops gather, the light one padded the same way.
        """
        if ti.static(not self.staged):
            self._list_loops(i, task, acc, names, ti.static(lanes == LIGHT_LANES))
        elif self.walks(i):
            self.walk(i, task, acc, names)
        else:
            ps = self.ps
            xi = ps.x[i]
            base, nf = i * self.stride, self.n_nbr[i]
            # one local array per component: contiguous vector loads in the task loop
            xs = [ti.Vector.zero(ti.f32, self.slots) for _ in ti.static(range(self.dim))]
            copy = {
                name: [
                    ti.Vector.zero(ti.f32, self.slots)
                    for _ in ti.static(range(max(1, self.width[name])))
                ]
                for name in ti.static(names)
            }
            stop = self._stage(i, base, nf, lanes, names, xs, copy)
            far = ti.Vector.unit(self.dim, 0, ti.f32) * self.far
            for k in range(stop):
                rij = ti.select(
                    k < nf, self.box.nearest_image(xi - self._get(xs, k, self.dim)), far
                )
                nb = {name: self._get(copy[name], k, self.width[name]) for name in ti.static(names)}
                task(i, self.nbr[base + k], nb, rij, ti.sqrt(rij.norm_sqr()), acc, True)
            self._other_loop(i, task, acc, names)

    @ti.func
    def _stage(
        self,
        i,
        base,
        count,
        lanes: ti.template(),
        names: ti.template(),
        xs: ti.template(),
        copy: ti.template(),
    ):
        """Copy the ``count`` list entries from ``base`` (x and the fields ``names``)
        into the local arrays ``xs``, ``copy``, then pad them to a multiple of
        ``lanes`` with i's own fields; return the padded count."""
        ps = self.ps
        for k in range(count):
            j = self.nbr[base + k]
            if j < 0:  # never taken: a loop with an exit stays scalar (no gathers)
                break
            self._put(xs, k, ps.x[j], self.dim)
            for name in ti.static(names):
                self._put(copy[name], k, self.source[name][j], self.width[name])
        stop = (count + lanes - 1) // lanes * lanes
        for k in range(count, stop):
            for name in ti.static(names):  # finite values, any
                self._put(copy[name], k, self.source[name][i], self.width[name])
        return stop

    @ti.func
    def _put(self, arr: ti.template(), k, value, width: ti.template()):
        """Slot k of the component arrays ``arr`` := value (a scalar for width 0)."""
        if ti.static(width == 0):
            arr[0][k] = value
        else:
            for d in ti.static(range(width)):
                arr[d][k] = value[d]

    @ti.func
    def _get(self, arr: ti.template(), k, width: ti.template()):
        """Slot k of the component arrays ``arr``: a scalar (width 0) or a vector."""
        if ti.static(width == 0):
            return arr[0][k]
        else:
            return ti.Vector([arr[d][k] for d in ti.static(range(width))])

    @ti.func
    def _list_loops(
        self,
        i,
        task: ti.template(),
        acc: ti.template(),
        names: ti.template(),
        padded: ti.template(),
    ):
        if self.walks(i):
            self.walk(i, task, acc, names)
        else:
            ps = self.ps
            xi = ps.x[i]
            base, nf = i * self.stride, self.n_nbr[i]
            stop = base + nf
            if ti.static(padded):
                stop = base + (nf + LIGHT_LANES - 1) // LIGHT_LANES * LIGHT_LANES
            far = ti.Vector.unit(self.dim, 0, ti.f32) * self.far
            for k in range(base, stop):
                j = self.nbr[k]  # past the list (padded): a stale entry (a valid index) or 0
                rij = self.box.nearest_image(xi - ps.x[j])
                if ti.static(padded):
                    rij = ti.select(k < base + nf, rij, far)
                nb = {name: self.source[name][j] for name in ti.static(names)}
                task(i, j, nb, rij, ti.sqrt(rij.norm_sqr()), acc, True)
            self._other_loop(i, task, acc, names)

    @ti.func
    def _other_loop(self, i, task: ti.template(), acc: ti.template(), names: ti.template()):
        ps = self.ps
        xi = ps.x[i]
        base = i * self.stride
        for k in range(base + self.stride - self.n_other[i], base + self.stride):
            j = self.nbr[k]
            if j < 0:  # never taken: keeps this short loop scalar (less code, as fast)
                break
            rij = self.box.nearest_image(xi - ps.x[j])
            nb = {name: self.source[name][j] for name in ti.static(names)}
            task(i, j, nb, rij, ti.sqrt(rij.norm_sqr()), acc, False)
