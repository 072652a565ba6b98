"""Neighbour search: a uniform grid (counting sort by cell) and Verlet neighbour lists.

Rebuild (all on ``ti.cpu`` too): count particles per cell with atomics, an exclusive
prefix sum written by hand (Taichi's ``PrefixSumExecutor`` is GPU-only), a scatter
into cell order, a stable insertion sort by ``pid`` inside each cell (so that the
order, and every floating-point sum over neighbours, is deterministic), a reorder of
the particle fields, and a list per particle of the particles within the list radius
r_l = (1 + skin) * support, in stencil order.

The sort key is the cell and the layer: fluid particles first (layer 0), then walls
and boundary particles (layer 1), each layer in cell order. A list keeps its fluid
neighbours apart from the others, so the pair loops over fluid neighbours know their
kind and mass without reading them (two gathers of eight per pair), and the build
finds each kind in its own layer's cells without reading kinds either.

Cells are r_l/2 wide along axis 0 and r_l along the others (for r_l = 2h: h x 2h),
numbered with axis 0 fastest. The cells a particle's neighbours can sit in are then
rows of 5 consecutive cells along axis 0, and each row is one contiguous range of
sorted particles: 3 ranges in 2D, 9 in 3D. Narrow cells scan 5/6 of the area that
square cells would, and walking whole rows removes the per-cell loop overhead.
Periodic axes wrap the stencil (a row that wraps along axis 0 splits into up to three
ranges). The list build measures a pair with its row's periodic shift; the pair
loops, run after particles may have wrapped, use the nearest periodic image.

The lists stay valid while no particle has moved more than skin * support / 2 since
the rebuild (Verlet 1967): a pair now within the support was then within r_l. The
step measures that displacement (:meth:`Grid.displacement_stage`) and rebuilds only
when it is exceeded, so the sort, the reorder and the list build run every few
steps, and the pair loops walk short lists without a data-dependent branch, which
LLVM vectorises.

On the CPU the continuity and force passes evaluate each fluid pair once
(:meth:`Grid.sweep`): the particle that owns the pair (the one earlier in the sorted
order; the later one across the periodic seam of the last axis) adds its share and
its partner's, so a list is walked for half its entries. A fluid particle's list
holds the pairs it owns first. The particles go in stripes of two cell slabs along
the last axis; an owned partner lies in the owner's stripe or the next, so the even
stripes run together, then the odd ones, without atomics, and the sums come out the
same whatever the thread count.
"""

import math

import taichi as ti

from .particles import FLUID, Particles

SCAN_BLOCK = 1024  # cells per block of the two-level prefix sum
ROW_REACH = 2  # cells along axis 0 on either side of a particle's own (cells are r_l/2)
MOVED_BLOCK = 1024  # particles per block of the displacement reduction
HEAVY_LANES = 8  # a staged pair-force loop runs in multiples of this (one vector iteration)
LIGHT_LANES = 32  # a staged kernel-sum loop: 8 lanes, interleaved 4 times
STRIPE_SLABS = 2  # cell slabs (along the last axis) per stripe of a pair sweep
# Taichi 1.7 runs a CPU range-for as one block of max(512, n / threads) consecutive
# iterations per thread (make_cpu_multithreaded_range_for): a loop over threads * 512
# iterations gives each thread its own 512
CPU_CHUNK = 512
# staged (CPU) passes evaluate each fluid pair once (Grid.sweep); False: from both ends,
# the sums the GPU path forms (tests compare the two)
PAIRS_ONCE = True
# what a visit of Grid.sweep sums: the owned fluid pairs of its list, the other kinds
# of its list, everything by walking the cells, or every pair from both ends
OWNED, OTHERS, WALKED, WHOLE = range(4)


def _absent(value) -> bool:
    """Whether an optional template argument was left out (Taichi scope has no ``is``)."""
    return value is None


@ti.data_oriented
class Grid:
    """Cells and neighbour lists for kernel support ``support`` on ``[lower, upper]``.

    ``skin`` widens the list radius to (1 + skin) * support; ``cap`` is the list length
    per particle (a particle with more neighbours walks the grid instead).
    """

    def __init__(
        self,
        particles: Particles,
        lower: tuple[float, ...],
        upper: tuple[float, ...],
        support: float,
        periodic: tuple[bool, ...],
        skin: float = 0.0,
        cap: int = 64,
        staged: bool = False,
    ) -> None:
        dim, n = particles.dim, particles.n
        self.ps, self.dim = particles, dim
        reach = support * (1.0 + skin)  # list radius r_l, m
        width = [reach / ROW_REACH] + [reach] * (dim - 1)
        self.shape = tuple(max(1, int((upper[a] - lower[a]) / width[a])) for a in range(dim))
        for a in range(dim):
            if periodic[a] and (upper[a] - lower[a]) < 3 * reach:
                raise ValueError(
                    f"periodic axis {a} must be at least 3 list radii long "
                    f"(kernel support plus skin, {3 * reach:.4g} m)"
                )
        self.lower = tuple(float(v) for v in lower)
        self.length = tuple(float(upper[a] - lower[a]) for a in range(dim))
        self.size = tuple(self.length[a] / self.shape[a] for a in range(dim))
        self.periodic = tuple(bool(p) for p in periodic)
        self.n_rows = 3 ** (dim - 1)  # stencil rows (row_range)
        self.reach2 = float(reach) ** 2
        self.half_skin = 0.5 * skin * support  # displacement that invalidates the lists, m
        self.cap = int(cap)
        self.n_cells = math.prod(self.shape)
        self.n_keys = 2 * self.n_cells  # (layer, cell): fluid, then walls and boundaries
        self.n_blocks = (self.n_keys + SCAN_BLOCK - 1) // SCAN_BLOCK
        self.count = ti.field(ti.i32, self.n_keys)  # particles in each cell of each layer
        self.start = ti.field(ti.i32, self.n_keys)  # first sorted index of each
        self._fill = ti.field(ti.i32, self.n_keys)
        self._block = ti.field(ti.i32, self.n_blocks)
        self._cell = ti.field(ti.i32, n)
        self.order = ti.field(ti.i32, n)
        self.stride = self.cap + 1  # list slots per particle: cap, and one the build spills into
        # neighbour lists, and the slots a padded loop may read past the last one
        self.nbr = ti.field(ti.i32, n * self.stride + LIGHT_LANES)
        self.far = float(reach)  # where padded entries sit: r_l, beyond the support, m
        self.n_nbr = ti.field(ti.i32, n)  # fluid neighbours, listed from the front
        self.n_other = ti.field(ti.i32, n)  # the others, from the back (sum > cap: overflow)
        self.n_own = ti.field(ti.i32, n)  # fluid pairs owned (staged), at the front
        self.own_cap = self.cap // 2 + 1  # more owned pairs: the particle walks the cells
        self.x_ref = ti.Vector.field(dim, ti.f32, n)  # positions at the last rebuild, m
        self.moved = ti.field(ti.f32, ())  # largest displacement since the rebuild, m
        self.overflowed = ti.field(ti.i32, ())  # particles whose list overflowed
        self.staged = bool(staged)
        # entries of the staged loops' local copies: a padded list fits
        self.slots = (self.cap + LIGHT_LANES - 1) // LIGHT_LANES * LIGHT_LANES
        # the fields a pair task may ask for, by name, and their widths (0: scalar)
        self.source = {name: getattr(particles, name) for name in ("v", "vw", "rho", "pr", "p")}
        self.width = {name: (dim if name in ("v", "vw") else 0) for name in self.source}
        # pair sweeps (staged): stripes of STRIPE_SLABS cell slabs along the last axis,
        # even stripes then odd ones; a periodic last axis needs an even count
        self.n_slabs = self.shape[dim - 1]
        self.slab_cells = self.n_cells // self.n_slabs
        stripes = self.n_slabs // STRIPE_SLABS
        if self.periodic[dim - 1]:
            stripes = stripes // 2 * 2 if self.n_slabs >= 5 else 1
        self.n_stripes = max(1, stripes)
        # across the periodic seam of the last axis the pair's owner is the other end
        self.seam = self.periodic[dim - 1] and self.n_stripes > 1
        self.slab = ti.field(ti.i32, n if self.seam else 1)  # cell slab at the rebuild
        self.threads = max(1, ti.lang.impl.current_cfg().cpu_max_num_threads)
        self.pairs_once = self.staged and PAIRS_ONCE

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
        for i in range(ps.n):
            xi = x[i]
            ci = self.cell_of(xi)
            base = i * self.stride
            nf, nb, own = 0, 0, 0
            if ps.kind[i] == FLUID:
                if ti.static(self.pairs_once):
                    own, nf = self._collect_owned_first(x, xi, ci, base, i)
                else:
                    nf = self._collect(x, xi, ci, base, 0)
                nb = self._collect(x, xi, ci, base, 1)
            else:
                nf = self._collect(x, xi, ci, base, 0)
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
    def nearest_image(self, d):
        """d with each periodic component wrapped into [-L/2, L/2]."""
        for a in ti.static(range(self.dim)):
            if ti.static(self.periodic[a]):
                # floor(s + 1/2), not round(s): LLVM lowers round to a libm call per
                # pair, floor to one (vectorisable) instruction
                d[a] -= self.length[a] * ti.floor(d[a] * (1.0 / self.length[a]) + 0.5)
        return d

    @ti.func
    def displacement_stage(self):
        """``moved``: the largest displacement of any particle since the last rebuild."""
        ps = self.ps
        self.moved[None] = 0.0
        for blk in range((ps.n + MOVED_BLOCK - 1) // MOVED_BLOCK):
            d2 = 0.0
            for i in range(blk * MOVED_BLOCK, ti.min((blk + 1) * MOVED_BLOCK, ps.n)):
                d2 = ti.max(d2, self.nearest_image(ps.x[i] - self.x_ref[i]).norm_sqr())
            ti.atomic_max(self.moved[None], ti.sqrt(d2))

    def needs_rebuild(self) -> bool:
        """Whether some particle moved far enough to invalidate the lists (syncs)."""
        return bool(self.moved[None] > self.half_skin)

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
                        rij = self.nearest_image(xi - ps.x[j])  # particles may have wrapped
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
                rij = ti.select(k < nf, self.nearest_image(xi - self._get(xs, k, self.dim)), far)
                nb = {name: self._get(copy[name], k, self.width[name]) for name in ti.static(names)}
                task(i, self.nbr[base + k], nb, rij, ti.sqrt(rij.norm_sqr()), acc, True)
            self._other_loop(i, task, acc, names)

    @ti.func
    def owns(self, i, j) -> ti.i32:
        """Whether the pair (i, j) of fluid particles is evaluated by i: j >= i in the
        sorted order (i itself included), reversed across the periodic seam of the
        last axis. Of i and j != i exactly one owns the pair."""
        own = j >= i
        if ti.static(self.seam):
            if j != i and ti.abs(self.slab[j] - self.slab[i]) > 2:
                own = not own
        return own

    @ti.func
    def stripe_start(self, s) -> ti.i32:
        """First sorted index of stripe s (s = n_stripes: the end of the fluid)."""
        slab = ti.select(s >= self.n_stripes, self.n_slabs, s * STRIPE_SLABS)
        return self.start[slab * self.slab_cells]

    @ti.func
    def sweep(self, visit: ti.template(), once: ti.template()):
        """``visit(i, part)`` for every fluid particle. With ``once`` (static) the
        visits may add to the fluid partners whose pairs they own
        (:meth:`for_each_pair_staged`); without, they write their own particle only
        (``part`` = ``WHOLE``).

        Each pair once (CPU), in three loops:
        1. ``OWNED``: the stripes of ``STRIPE_SLABS`` cell slabs along the last axis,
           the even ones, then the odd ones, each stripe's particles in sorted order by
           one worker. A particle owns partners in its own stripe and the next only
           (its list reaches one slab up), so no two stripes that run together write
           the same particle, and every sum is added in the same order whatever the
           thread count. Workers take every ``threads``-th stripe of a phase
           (neighbouring stripes hold similar numbers of particles);
        2. ``OTHERS``: the walls and boundary particles of each list, in parallel;
        3. ``WALKED``: the particles whose lists overflowed, which walk the cells, in
           one serial loop (a walker may have moved a slab since the rebuild; a few
           per thousand particles).
        The owned pairs' code is compiled once per phase; the other two parts once.
        """
        ps = self.ps
        if ti.static(self.pairs_once and once):
            workers = self.threads
            for phase in ti.static(range(min(2, self.n_stripes))):
                count = (self.n_stripes - phase + 1) // 2  # stripes in this phase
                for q in range(workers * CPU_CHUNK):
                    if q % CPU_CHUNK == 0:  # worker w: every workers-th stripe from its w-th
                        w = q // CPU_CHUNK
                        for u in range((count - w + workers - 1) // workers):
                            s = 2 * (w + u * workers) + phase
                            for i in range(self.stripe_start(s), self.stripe_start(s + 1)):
                                if not self.walks_pairs(i):
                                    visit(i, OWNED)
            for i in range(ps.n):
                if ps.kind[i] == FLUID and not self.walks_pairs(i):
                    visit(i, OTHERS)
            ti.loop_config(serialize=True)
            for i in range(ps.n):
                if ps.kind[i] == FLUID and self.walks_pairs(i):
                    visit(i, WALKED)
        else:
            for i in range(ps.n):
                if ps.kind[i] == FLUID:
                    visit(i, WHOLE)

    @ti.func
    def walks_pairs(self, i):
        """Whether fluid particle i's pairs come from walking the cells: its list
        overflowed, or it owns more pairs than its copies hold."""
        return self.walks(i) or self.n_own[i] > self.own_cap

    @ti.func
    def for_each_pair_staged(
        self,
        i,
        task: ti.template(),
        acc: ti.template(),
        names: ti.template(),
        lanes: ti.template(),
        target: ti.template(),
        width: ti.template(),
        part: ti.template(),
    ):
        """:meth:`for_each_neighbour_staged` evaluating each fluid pair once, for a
        symmetric sum: the task adds i's share to ``acc`` and returns j's, which goes
        into ``target[j]`` (``width``: 0 for a scalar, else its components), for the
        pairs i owns (:meth:`owns`); i's own pair goes into ``acc`` only. Its other
        neighbours (walls, boundary particles) it sums alone. ``part`` (static, from
        :meth:`sweep`): ``OWNED`` the owned fluid pairs of the list, ``OTHERS`` the
        other kinds of the list, ``WALKED`` both by walking the cells, ``WHOLE`` every
        pair from both ends, nothing scattered (the GPU path).
        """
        if ti.static(part == WHOLE):
            self.for_each_neighbour_staged(i, task, acc, names, lanes)
        elif ti.static(part == WALKED):
            self.walk(i, task, acc, names, target)
        elif ti.static(part == OTHERS):
            self._other_loop(i, task, acc, names)
        else:
            pad = ti.static((self.own_cap + lanes - 1) // lanes * lanes)  # copy slots
            ps = self.ps
            xi = ps.x[i]
            base = i * self.stride
            xs = [ti.Vector.zero(ti.f32, pad) for _ in ti.static(range(self.dim))]
            copy = {
                name: [
                    ti.Vector.zero(ti.f32, pad) for _ in ti.static(range(max(1, self.width[name])))
                ]
                for name in ti.static(names)
            }
            out = [ti.Vector.zero(ti.f32, pad) for _ in ti.static(range(max(1, width)))]
            m = self.n_own[i]
            stop = self._stage(i, base, m, lanes, names, xs, copy)
            far = ti.Vector.unit(self.dim, 0, ti.f32) * self.far
            for k in range(stop):
                rij = ti.select(k < m, self.nearest_image(xi - self._get(xs, k, self.dim)), far)
                nb = {name: self._get(copy[name], k, self.width[name]) for name in ti.static(names)}
                share = task(i, self.nbr[base + k], nb, rij, ti.sqrt(rij.norm_sqr()), acc, True)
                self._put(out, k, share, width)
            for k in range(m):
                j = self.nbr[base + k]
                if j != i:  # a plain load and store: ``+=`` on a field is atomic
                    target[j] = target[j] + self._get(out, k, width)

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
                rij = self.nearest_image(xi - ps.x[j])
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
            rij = self.nearest_image(xi - ps.x[j])
            nb = {name: self.source[name][j] for name in ti.static(names)}
            task(i, j, nb, rij, ti.sqrt(rij.norm_sqr()), acc, False)
