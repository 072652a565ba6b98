"""The neighbour grid: cells, the sort by cell, Verlet lists and the pair loops.

The rebuild (on ``ti.cpu`` too) sorts the particles by cell (``sort``), reorders
the particle fields and builds a list per particle of the particles within the list
radius r_l = (1 + skin) * support (``lists``); the geometry of cells and stencil rows
is in ``cells``, the loops that call a per-pair task in ``traversal``, and the CPU
sweeps that evaluate each fluid pair once in ``sweep``. :class:`Grid` holds the
fields and joins them.
"""

import math

import taichi as ti

from ...config.derived import PERIODIC_RADII, list_radius
from ..blocks import threads
from ..domain import Box
from ..particles import Particles
from . import sweep
from .cells import ROW_REACH, CellIndex
from .lists import VerletLists
from .sort import SCAN_BLOCK, CellSort
from .sweep import STRIPE_SLABS, PairSweep
from .traversal import LIGHT_LANES, Traversal


@ti.data_oriented
class Grid(CellIndex, CellSort, VerletLists, Traversal, PairSweep):
    """Cells and neighbour lists for kernel support ``support`` on ``[lower, upper]``.

    ``skin`` widens the list radius to (1 + skin) * support; ``cap`` is the list length
    per particle (a particle with more neighbours walks the grid instead); ``fields``
    names the particle fields a pair task may read of its neighbours; ``staged``: the
    CPU's staged copies and pair-once sweeps.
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
        fields: tuple[str, ...] = (),
    ) -> None:
        dim, n = particles.dim, particles.n
        self.ps, self.dim = particles, dim
        reach = list_radius(support, skin)  # list radius r_l, m
        width = [reach / ROW_REACH] + [reach] * (dim - 1)
        self.shape = tuple(max(1, int((upper[a] - lower[a]) / width[a])) for a in range(dim))
        for a in range(dim):
            if periodic[a] and (upper[a] - lower[a]) < PERIODIC_RADII * reach:
                raise ValueError(  # config/checks.py tells the user; this guards the API
                    f"periodic axis {a} must be at least {PERIODIC_RADII} list radii long "
                    f"(kernel support plus skin, {PERIODIC_RADII * reach:.4g} m)"
                )
        self.box = Box(lower, upper, periodic)  # the grid's region and its periodic images
        self.lower, self.length, self.periodic = self.box.lower, self.box.length, self.box.periodic
        self.size = tuple(self.length[a] / self.shape[a] for a in range(dim))
        self.n_rows = 3 ** (dim - 1)  # stencil rows (row_range)
        self.reach2 = float(reach) ** 2
        self.half_skin = 0.5 * skin * support  # displacement that invalidates the lists, m
        self.cap = int(cap)
        self.n_cells = math.prod(self.shape)
        self.n_keys = 2 * self.n_cells  # (layer, cell): fluid, then walls and boundaries
        self.n_blocks = (self.n_keys + SCAN_BLOCK - 1) // SCAN_BLOCK
        self.staged = bool(staged)
        self._allocate(n, dim, reach)
        # the particle fields a pair task may ask for, by name, and their widths (0: scalar)
        self.source = {name: getattr(particles, name) for name in fields}
        self.width = {name: particles.width(name) for name in self.source}
        self.threads = threads()  # the CPU threads a range-for is split among
        self._plan_stripes(n)
        self.pairs_once = self.staged and sweep.PAIRS_ONCE

    def _allocate(self, n: int, dim: int, reach: float) -> None:
        """The sort's and the lists' fields, each with its meaning."""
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
        # the fluid particles that walk the cells, in sorted order (sweep.list_walkers)
        self.walkers = ti.field(ti.i32, n)
        self.n_walkers = ti.field(ti.i32, ())
        self.x_ref = ti.Vector.field(dim, ti.f32, n)  # positions at the last rebuild, m
        self.moved = ti.field(ti.f32, ())  # largest displacement since the rebuild, m
        self.overflowed = ti.field(ti.i32, ())  # particles whose list overflowed
        # entries of the staged loops' local copies: a padded list fits
        self.slots = (self.cap + LIGHT_LANES - 1) // LIGHT_LANES * LIGHT_LANES

    def _plan_stripes(self, n: int) -> None:
        """The stripes of the pair sweeps (``sweep``)."""
        dim = self.dim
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
        # a sweep's blocks of stripes, one a worker, and their flags (sweep._sweep_block);
        # at least 2, so that 1 and 2 threads add every sum in the same order
        self.sweep_blocks = max(2, self.threads)
        self.stripe_done = ti.field(ti.i32, self.sweep_blocks)  # a block's last stripe
        self.first_done = ti.field(ti.i32, 1)  # stripe 0 (the periodic seam)
