"""Verlet neighbour lists: the build, and the displacement that invalidates them.

A list per particle holds the particles within the list radius r_l = (1 + skin) *
support, in stencil order. A list keeps its fluid neighbours apart from the others,
so the pair loops over fluid neighbours know their kind and mass without reading
them, and the build finds each kind in its own layer's cells without reading kinds
either.

The lists stay valid while no particle has moved more than skin * support / 2 since
the rebuild (Verlet 1967): a pair now within the support was then within r_l. The
step measures that displacement (:meth:`VerletLists.displacement_stage`; on the CPU
in the drift's and the body placement's passes) and rebuilds only when it is
exceeded, so the sort, the reorder and the list build run every few steps, and the
pair loops walk short lists without a data-dependent branch, which LLVM vectorises.
"""

import taichi as ti

from ..blocks import reduce_blocks


class VerletLists:
    """Mixin of :class:`~snake_taichi.physics.neighbours.grid.Grid`: lists."""

    @ti.func
    def rebuild_stage(self):
        """Sort particles by cell, reorder the particle fields and rebuild the lists."""
        self.sort(self.ps.x)
        self.ps.permute(self.order)
        self.build_lists(self.ps.x)

    @ti.kernel
    def rebuild(self):
        """:meth:`rebuild_stage` as a kernel of its own."""
        self.rebuild_stage()

    @ti.kernel
    def rebuild_at_reference(self):
        """Cells and lists as the last rebuild left them, from the restored ``x_ref``.

        The particles are still in the order that rebuild sorted them into, so the
        sort is the identity and the lists come out the same: a resumed run then
        rebuilds on the same steps as an uninterrupted one.
        """
        self.sort(self.x_ref)
        self.build_lists(self.x_ref)
        self.displacement_stage()

    @ti.func
    def build_lists(self, x: ti.template()):
        """Each particle's list: the particles within r_l of it at positions ``x``, in
        stencil order, the fluid from the front of its slots and the others from the
        back (walls and boundary particles list fluid only: their passes need nothing
        else); ``x_ref`` = ``x``. With each pair once (:meth:`sweep`), a fluid
        particle's fluid entries hold the ``n_own`` pairs it owns (:meth:`owns`)
        first, each part in stencil order."""
        ps = self.ps
        self.overflowed[None] = 0
        if ti.static(self.seam):
            for i in range(ps.n):
                self.slab[i] = self.cell_of(x[i])[self.dim - 1]
        # the fluid's range, then the rest's (Particles): one loop over all n gave one
        # thread the fluid's long lists and the other the walls' short ones
        for i in range(ps.n_fluid):
            xi = x[i]
            ci = self.cell_of(xi)
            base = i * self.stride
            nf, own = 0, 0
            if ti.static(self.pairs_once):
                own, nf = self._collect_owned_first(x, xi, ci, base, i)
            else:
                nf = self._collect(x, xi, ci, base, 0)
            self._close_list(i, xi, nf, self._collect(x, xi, ci, base, 1), own)
        for i in range(ps.n_fluid, ps.n):
            xi = x[i]
            nf = self._collect(x, xi, self.cell_of(xi), i * self.stride, 0)
            self._close_list(i, xi, nf, 0, 0)
        if ti.static(self.pairs_once):
            self.list_walkers()

    @ti.func
    def _close_list(self, i, xi, nf, nb, own):
        """Record i's list: its fluid, other and owned entries, where it was built, and
        whether it overflowed."""
        self.n_nbr[i] = nf
        self.n_other[i] = nb
        self.n_own[i] = own
        self.x_ref[i] = xi
        if nf + nb > self.cap:
            ti.atomic_add(self.overflowed[None], 1)

    @ti.func
    def _collect(self, x: ti.template(), xi, ci, base, layer: ti.template()) -> ti.i32:
        """Store the j of ``layer`` within r_l of xi into the slots from ``base``: from
        the front for layer 0, from the back for layer 1; return how many.

        Branch-free compaction: always store into the next free slot, advance only when
        j is inside. The back's slots meet the front's only once nf + nb > cap, and
        then the particle walks the cells instead.
        """
        n = 0
        for s in range(self.n_rows):
            for part in range(self.n_parts(ci)):
                j0, j1, shift = self.row_range(ci, s, part, layer)
                n = self._compact(x, xi, base, j0, j1, shift, n, layer)
        return n

    @ti.func
    def _collect_owned_first(self, x: ti.template(), xi, ci, base, i):
        """:meth:`_collect` of fluid particle i's fluid neighbours, the pairs it owns
        (:meth:`owns`) first; return (owned, all). Each part is a clipped range of each
        stencil row: j >= i, or j < i in a row across the seam of a periodic last axis.
        """
        rows = ti.static(self.n_rows * 3)  # rows times their stretches, at most
        lo, hi = ti.Vector.zero(ti.i32, rows), ti.Vector.zero(ti.i32, rows)
        shifts = [ti.Vector.zero(ti.f32, rows) for _ in ti.static(range(self.dim))]
        nr = 0
        for s in range(self.n_rows):
            for part in range(self.n_parts(ci)):
                j0, j1, shift = self.row_range(ci, s, part, 0)
                lo[nr], hi[nr] = j0, j1
                for a in ti.static(range(self.dim)):
                    shifts[a][nr] = shift[a]
                nr += 1
        n, own = 0, 0
        for side in range(2):  # 0: the owned pairs, 1: the others
            for r in range(nr):
                j0, j1 = lo[r], hi[r]
                shift = ti.Vector([shifts[a][r] for a in ti.static(range(self.dim))])
                reverse = False
                if ti.static(self.seam):
                    reverse = shift[self.dim - 1] != 0.0
                if (side == 0) != reverse:
                    j0 = ti.max(j0, i)
                else:
                    j1 = ti.min(j1, i)
                n = self._compact(x, xi, base, j0, j1, shift, n, 0)
            if side == 0:
                own = n
        return own, n

    @ti.func
    def _compact(self, x: ti.template(), xi, base, j0, j1, shift, n, layer: ti.template()):
        for j in range(j0, j1):
            rij = xi - x[j] - shift  # x is what the cells were sorted by
            slot = ti.min(n, self.cap)
            if ti.static(layer == 1):
                slot = self.cap - slot
            self.nbr[base + slot] = j
            n += ti.select(rij.norm_sqr() < self.reach2, 1, 0)
        return n

    @ti.func
    def moved2(self, i, x):
        """The squared displacement of particle i, now at ``x``, since the last rebuild."""
        return self.box.nearest_image(x - self.x_ref[i]).norm_sqr()

    @ti.func
    def displacement_stage(self):
        """``moved``: the largest displacement of any particle since the last rebuild
        (a GPU's step, and lists restored from a checkpoint; the CPU's step takes it in
        its drift's passes)."""
        ps = self.ps
        count, size = ti.static(reduce_blocks(ps.n))  # blocks that span the threads
        self.moved[None] = 0.0
        for blk in range(count):
            d2 = 0.0
            for i in range(blk * size, ti.min((blk + 1) * size, ps.n)):
                d2 = ti.max(d2, self.moved2(i, ps.x[i]))
            ti.atomic_max(self.moved[None], ti.sqrt(d2))

    def needs_rebuild(self) -> bool:
        """Whether some particle moved far enough to invalidate the lists (syncs)."""
        return bool(self.moved[None] > self.half_skin)
