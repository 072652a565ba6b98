"""The neighbour grid against an O(N^2) brute-force search."""

import numpy as np
import pytest
import taichi as ti

from snake_taichi.physics import backend
from snake_taichi.physics.neighbours import HEAVY_LANES, LIGHT_LANES, Grid
from snake_taichi.physics.particles import BODY, FLUID, WALL, Particles


@ti.data_oriented
class NeighbourProbe:
    """Per particle: neighbour count, sum of neighbour ids and of their squares, read
    from the neighbour's copied fields (its id carried as rho), and how many neighbours
    came with another particle's fields. With ``lanes``, through the staged loop padded
    to that many entries, else through the plain loop."""

    def __init__(self, grid: Grid, support: float, lanes: int = 0) -> None:
        self.grid, n = grid, grid.ps.n
        self.support, self.lanes = support, lanes
        self.count = ti.field(ti.i64, n)
        self.ids = ti.field(ti.i64, n)
        self.ids2 = ti.field(ti.i64, n)
        self.mixed = ti.field(ti.i64, n)

    @ti.func
    def _task(self, i, j, nb: ti.template(), rij, r, acc: ti.template(), fluid_j: ti.template()):
        # the lists reach past the support (the skin): count only j within it, as
        # kernel-weighted tasks do by vanishing there
        inside = ti.select(r < self.support, 1, 0)
        pid = ti.cast(nb["rho"], ti.i64) * inside
        mixed = ti.select(self.grid.ps.pid[j] != ti.cast(nb["rho"], ti.i32), 1, 0) * inside
        acc += ti.Vector([inside, pid, pid * pid, mixed], dt=ti.i64)

    @ti.kernel
    def run(self):
        ps = self.grid.ps
        for i in range(ps.n):
            ps.rho[i] = ti.cast(ps.pid[i], ti.f32)  # exact below 2^24
        for i in range(ps.n):
            acc = ti.Vector([0, 0, 0, 0], dt=ti.i64)
            if ti.static(self.lanes):
                self.grid.for_each_neighbour_staged(i, self._task, acc, ("rho",), self.lanes)
            else:
                self.grid.for_each_neighbour(i, self._task, acc, ("rho",))
            pid = ps.pid[i]
            self.count[pid] = acc[0]
            self.ids[pid] = acc[1]
            self.ids2[pid] = acc[2]
            self.mixed[pid] = acc[3]


def brute_force(x: np.ndarray, support: float, lengths: np.ndarray | None):
    d = x[:, None, :] - x[None, :, :]
    if lengths is not None:
        per = np.isfinite(lengths)
        d[..., per] -= lengths[per] * np.round(d[..., per] / lengths[per])
    near = (d**2).sum(axis=2) < support**2
    ids = np.arange(len(x), dtype=np.int64)
    return near.sum(axis=1), near @ ids, near @ (ids * ids)


def grid_result(x, lower, upper, support, periodic, skin=0.25, cap=64, moved=None, lanes=0):
    """Probe counts after a rebuild at x; with ``moved`` (displacements), after the
    particles moved by it without a rebuild (periodic axes wrapped); with ``lanes``,
    through the staged loop (a grid that stages)."""
    backend.init("cpu")
    ps = Particles(len(x), x.shape[1])
    ps.x.from_numpy(x.astype(np.float32))
    ps.pid.from_numpy(np.arange(len(x), dtype=np.int32))
    grid = Grid(
        ps, lower, upper, support, periodic, skin=skin, cap=cap, staged=lanes > 0, fields=("rho",)
    )
    grid.rebuild()
    if moved is not None:
        pid = ps.pid.to_numpy()
        lo, length = np.asarray(lower), np.asarray(upper) - np.asarray(lower)
        new = x[pid] + moved[pid]
        per = np.asarray(periodic)
        new[:, per] = lo[per] + (new[:, per] - lo[per]) % length[per]
        ps.x.from_numpy(new.astype(np.float32))
    probe = NeighbourProbe(grid, support, lanes)
    probe.run()
    assert not probe.mixed.to_numpy().any()  # each neighbour's fields are its own
    starts, counts = grid.start.to_numpy(), grid.count.to_numpy()
    assert counts.sum() == len(x)
    assert np.all(starts == np.concatenate([[0], np.cumsum(counts)[:-1]]))
    assert sorted(ps.pid.to_numpy()) == list(range(len(x)))
    return grid, (probe.count.to_numpy(), probe.ids.to_numpy(), probe.ids2.to_numpy())


def positions_by_pid(grid: Grid) -> np.ndarray:
    return grid.ps.numpy_by_pid("x").astype(np.float64)


def configurations():
    rng = np.random.default_rng(7)
    uniform = rng.uniform(0, 1, size=(600, 2))
    clustered = np.concatenate(
        [rng.normal(c, 0.03, size=(150, 2)) for c in ((0.2, 0.2), (0.8, 0.5), (0.5, 0.9))]
    ).clip(0, 0.999)
    border = np.concatenate(
        [rng.uniform(0, 1, size=(200, 2)) * [1, 0.02], rng.uniform(0, 1, size=(200, 2)) * [0.02, 1]]
    )
    border = np.concatenate([border, 1 - border * 0.999])
    return {"uniform": uniform, "clustered": clustered, "border": border}


@pytest.mark.parametrize("name", ["uniform", "clustered", "border"])
def test_grid_matches_brute_force(name: str) -> None:
    x = configurations()[name]
    support = 0.07
    _, got = grid_result(x, (0.0, 0.0), (1.0, 1.0), support, (False, False))
    want = brute_force(x.astype(np.float32).astype(np.float64), support, None)
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(g, w)


@pytest.mark.parametrize(
    "periodic,lanes",
    [
        ((True, True), 0),
        ((True, False), 0),
        ((True, True), HEAVY_LANES),
        ((True, False), LIGHT_LANES),
    ],
)
def test_periodic_grid_matches_brute_force(periodic, lanes: int) -> None:
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 1, size=(800, 2)) * [1.0, 0.5]
    x[:100, 0] = rng.uniform(0, 0.05, 100)  # crowd the seam
    x[100:200, 0] = rng.uniform(0.95, 1.0, 100)
    support = 0.1
    _, got = grid_result(x, (0.0, 0.0), (1.0, 0.5), support, periodic, lanes=lanes)
    lengths = np.array([1.0 if periodic[0] else np.inf, 0.5 if periodic[1] else np.inf])
    want = brute_force(x.astype(np.float32).astype(np.float64), support, lengths)
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(g, w)


def test_shortest_periodic_axis_counts_each_neighbour_once() -> None:
    # 3.1 supports along x: the 5-cell rows wrap at both ends of a 6-cell axis, and a
    # pair must still be found once, through its nearest image only
    rng = np.random.default_rng(7)
    x = rng.uniform(0, 1, size=(300, 2)) * [0.31, 0.4]
    _, got = grid_result(x, (0.0, 0.0), (0.31, 0.4), 0.1, (True, False), skin=0.0)
    want = brute_force(x.astype(np.float32).astype(np.float64), 0.1, np.array([0.31, np.inf]))
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(g, w)


@pytest.mark.parametrize("lanes", [0, HEAVY_LANES])
def test_grid_3d_matches_brute_force(lanes: int) -> None:
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 1, size=(500, 3))
    periodic = (False, True, False)
    _, got = grid_result(x, (0.0,) * 3, (1.0,) * 3, 0.15, periodic, cap=160, lanes=lanes)
    want = brute_force(
        x.astype(np.float32).astype(np.float64), 0.15, np.array([np.inf, 1.0, np.inf])
    )
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(g, w)


@pytest.mark.parametrize("periodic,lanes", [((True, True), 0), ((False, False), HEAVY_LANES)])
def test_lists_stay_valid_while_particles_move_under_half_the_skin(periodic, lanes: int) -> None:
    # Verlet (1967): after moves of up to skin * support / 2, every pair now within the
    # support is still in the lists (or found by the walk), across periodic seams too
    rng = np.random.default_rng(13)
    x = rng.uniform(0, 1, size=(800, 2)) * [1.0, 0.5]
    x[:100, 0] = rng.uniform(0, 0.05, 100)
    support, skin = 0.1, 0.3
    half = 0.5 * skin * support
    step = rng.normal(size=x.shape)
    step *= (0.999 * half * rng.uniform(0, 1, len(x)))[:, None] / np.linalg.norm(step, axis=1)[
        :, None
    ]
    grid, got = grid_result(
        x, (0.0, 0.0), (1.0, 0.5), support, periodic, skin, moved=step, lanes=lanes
    )
    lengths = np.array([1.0 if periodic[0] else np.inf, 0.5 if periodic[1] else np.inf])
    want = brute_force(positions_by_pid(grid), support, lengths)
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(g, w)
    displacement = TaichiDisplacement(grid)
    assert 0.9 * half < displacement.measure() < half
    assert not grid.needs_rebuild()
    grid.ps.x[0] = grid.ps.x[0] + ti.Vector([0.0, 1.01 * half])
    assert displacement.measure() > half and grid.needs_rebuild()


@ti.data_oriented
class KindProbe:
    """Per particle: fluid and other neighbours within the support (by their kind), and
    how many neighbours were passed as fluid that are not."""

    def __init__(self, grid: Grid, support: float) -> None:
        self.grid, self.support = grid, support
        self.counts = ti.Vector.field(3, ti.i32, grid.ps.n)

    @ti.func
    def _task(self, i, j, nb: ti.template(), rij, r, acc: ti.template(), fluid_j: ti.template()):
        inside = ti.select(r < self.support, 1, 0)
        is_fluid = ti.select(self.grid.ps.kind[j] == FLUID, 1, 0)
        wrong = 0
        if ti.static(fluid_j):
            wrong = 1 - is_fluid
        acc += ti.Vector([inside * is_fluid, inside * (1 - is_fluid), wrong])

    @ti.kernel
    def run(self):
        for i in range(self.grid.ps.n):
            acc = ti.Vector([0, 0, 0])
            self.grid.for_each_neighbour(i, self._task, acc, ())
            self.counts[self.grid.ps.pid[i]] = acc


@pytest.mark.parametrize("cap", [64, 6])
def test_lists_split_fluid_from_walls_and_boundaries(cap: int) -> None:
    # fluid neighbours come flagged as fluid (the pair loops then read neither kind nor
    # mass), and nothing else does; walls and boundary particles see only the fluid.
    # cap = 6 makes most particles overflow and walk the cells (flag off, kinds read),
    # which must find the same neighbours.
    rng = np.random.default_rng(17)
    x = configurations()["uniform"]
    kind = rng.choice([FLUID, WALL, BODY], size=len(x), p=[0.6, 0.2, 0.2]).astype(np.int32)
    support = 0.07
    backend.init("cpu")
    ps = Particles(len(x), 2, int((kind == FLUID).sum()))
    ps.x.from_numpy(x.astype(np.float32))
    ps.pid.from_numpy(np.arange(len(x), dtype=np.int32))
    ps.kind.from_numpy(kind)
    grid = Grid(ps, (0.0, 0.0), (1.0, 1.0), support, (False, False), skin=0.25, cap=cap)
    grid.rebuild()
    assert (grid.overflowed[None] > 100) == (cap == 6)
    assert np.all(np.diff(ps.kind.to_numpy() != FLUID) >= 0)  # fluid first, then the rest
    probe = KindProbe(grid, support)
    probe.run()
    got = probe.counts.to_numpy()
    x32 = x.astype(np.float32).astype(np.float64)
    near = ((x32[:, None, :] - x32[None, :, :]) ** 2).sum(axis=2) < support**2
    fluid = kind == FLUID
    assert np.array_equal(got[:, 0], near[:, fluid].sum(axis=1))
    assert np.array_equal(got[:, 1], np.where(fluid, near[:, ~fluid].sum(axis=1), 0))
    assert not got[:, 2].any()


@pytest.mark.parametrize("lanes", [0, HEAVY_LANES])
def test_overflowing_lists_fall_back_to_the_grid(lanes: int) -> None:
    x = configurations()["clustered"]
    grid, got = grid_result(x, (0.0, 0.0), (1.0, 1.0), 0.07, (False, False), cap=6, lanes=lanes)
    assert grid.overflowed[None] > 100  # most clustered particles have more than 6
    want = brute_force(x.astype(np.float32).astype(np.float64), 0.07, None)
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(g, w)


@ti.data_oriented
class TaichiDisplacement:
    def __init__(self, grid: Grid) -> None:
        self.grid = grid

    @ti.kernel
    def _run(self):
        self.grid.displacement_stage()

    def measure(self) -> float:
        self._run()
        return float(self.grid.moved[None])


def test_order_within_cells_is_stable() -> None:
    rng = np.random.default_rng(11)
    x = rng.uniform(0, 1, size=(400, 2))
    backend.init("cpu")
    ps = Particles(len(x), 2)
    ps.x.from_numpy(x.astype(np.float32))
    ps.pid.from_numpy(np.arange(len(x), dtype=np.int32))
    grid = Grid(ps, (0.0, 0.0), (1.0, 1.0), 0.1, (False, False))
    grid.rebuild()
    pid = ps.pid.to_numpy()
    for s, c in zip(grid.start.to_numpy(), grid.count.to_numpy(), strict=True):
        assert np.all(np.diff(pid[s : s + c]) > 0)


@ti.kernel
def _owner_mismatches(grid: ti.template()) -> ti.i32:
    """List entries where Grid.owns (the walk's rule) disagrees with the list's parts."""
    bad = 0
    for i in range(grid.ps.n):
        base = i * grid.stride
        for k in range(grid.n_nbr[i]):
            j = grid.nbr[base + k]
            if grid.owns(i, j) != (k < grid.n_own[i]):
                bad += 1
    return bad


@pytest.mark.parametrize(
    ("upper", "periodic"),
    [
        ((1.0, 1.0), (False, False)),
        ((1.0, 0.8), (True, True)),  # across the seam of the last axis, the other end
        ((0.6, 0.6, 1.2), (False, False, True)),
    ],
)
def test_each_fluid_pair_has_one_owner_in_its_stripe_or_the_next(upper, periodic) -> None:
    # Grid.sweep runs the even stripes, then the odd ones, each in one task: it is
    # race-free only if every pair a particle owns lies in its own stripe or the next
    # (cyclically), and exact only if every listed pair has exactly one owner.
    rng = np.random.default_rng(11)
    dim = len(upper)
    x = rng.uniform(0, 1, size=(900 if dim == 2 else 1500, dim)) * upper
    grid, _ = grid_result(x, (0.0,) * dim, upper, 0.07 if dim == 2 else 0.1, periodic, lanes=8)
    assert grid.pairs_once and grid.n_stripes >= 4
    assert grid.seam == periodic[-1]
    assert _owner_mismatches(grid) == 0
    nbr, nf, own = grid.nbr.to_numpy(), grid.n_nbr.to_numpy(), grid.n_own.to_numpy()
    start = grid.start.to_numpy()
    s = np.arange(grid.n_stripes + 1)
    bounds = start[np.minimum(2 * s, grid.n_slabs) * grid.slab_cells]
    bounds[-1] = start[grid.n_cells]
    stripe = np.searchsorted(bounds, np.arange(grid.ps.n), side="right") - 1
    owners: dict[tuple[int, int], int] = {}
    listed = set()
    for i in range(grid.ps.n):
        row = nbr[i * grid.stride : i * grid.stride + nf[i]]
        assert i in row[: own[i]]  # i's own pair, owned
        for k, j in enumerate(row):
            if j == i:
                continue
            listed.add((min(i, j), max(i, j)))
            if k < own[i]:
                key = (min(i, j), max(i, j))
                owners[key] = owners.get(key, 0) + 1
                assert (stripe[j] - stripe[i]) % grid.n_stripes in (0, 1), (i, j)
    assert set(owners) == listed
    assert set(owners.values()) == {1}
    if grid.seam:
        assert grid.n_stripes % 2 == 0
