"""Diagnostics of a running simulation: the per-step health numbers, the checks that
stop an unstable run, and the vorticity field.

The health numbers are reduced in one pass after every step; :func:`check_health`
turns them into a :class:`~snake_taichi.errors.SimulationError` that names the
step, the time, the check that fired and its likely cause. The vorticity
omega = curl v is the SPH estimate sum_j m_j / rho_j (v_j - v_i) x grad W_ij
(Monaghan 1992, eq. 4.3 for a gradient of v).
"""

import math
from dataclasses import dataclass

import numpy as np
import taichi as ti

from ..config.derived import Derived
from ..config.schema import Scene
from ..errors import SimulationError
from ..setup.kinds import FLUID, WALL
from .blocks import reduce_blocks

# indices into the per-step statistics
S_VMAX, S_AMAX, S_DENS, S_BAD, S_OUT, S_STRETCH, S_RHOMAX = range(7)
N_STATS = 7
# a block's running numbers (Health.zero)
B_VMAX, B_AMAX, B_DENS, B_RHOMAX, B_BAD, B_OUT = range(6)
N_BLOCK = 6


@dataclass(frozen=True)
class StepStats:
    """Cheap per-step health numbers (fluid and body particles)."""

    max_speed: float  # m/s
    max_accel: float  # m/s^2
    max_density_error: float  # max |rho/rho0 - 1| over fluid
    non_finite: int  # particles with NaN/inf position, velocity or density
    escaped: int  # fluid particles outside the domain
    max_stretch: float = 0.0  # largest |d - L0| / L0 of a metaball link
    max_density_ratio: float = 1.0  # largest rho/rho0 over fluid (compression)


def stats_from(values) -> StepStats:
    """StepStats from the raw statistics vector (kernel output or checkpoint)."""
    v = [float(x) for x in values]
    return StepStats(
        v[S_VMAX], v[S_AMAX], v[S_DENS], int(v[S_BAD]), int(v[S_OUT]), v[S_STRETCH], v[S_RHOMAX]
    )


@ti.data_oriented
class Health:
    """The health-number reduction over particles and metaball links."""

    def __init__(self, der: Derived, ps, fluid, bodies, domain) -> None:
        self.der, self.ps, self.bodies, self.dim = der, ps, bodies, der.dim
        self.fluid_model = fluid
        self.domain = domain
        self.escape_tol = float(der.dx)  # how far outside a face a fluid particle has escaped
        # one vector, so that reading it back is one host access (to_numpy: a kernel launch)
        self._stats = ti.Vector.field(N_STATS, ti.f32, ())
        self._stretch = ti.field(ti.f32, ())

    def read(self) -> StepStats:
        """The numbers of the last :meth:`measure` (one host access)."""
        return stats_from(self._stats[None].to_list())

    @ti.func
    def zero(self):
        """A block's running numbers (:meth:`fluid`, :meth:`add`), none seen yet."""
        return ti.Vector.zero(ti.f32, N_BLOCK)

    @ti.func
    def _finite(self, i) -> ti.i32:
        finite = True
        for d in ti.static(range(self.dim)):
            xd, vd = self.ps.x[i][d], self.ps.v[i][d]
            if not (xd == xd and vd == vd) or ti.abs(xd) + ti.abs(vd) > 1e30:
                finite = False
        return finite

    @ti.func
    def fluid(self, i, s):
        """``s`` (:meth:`zero`) with fluid particle i's numbers taken in."""
        ps = self.ps
        finite = self._finite(i)
        r = ps.rho[i]
        if not (r == r) or ti.abs(r) > 1e30:
            finite = False
        own = r  # the fluid's own density: kernel-mode metaballs' solid removed
        if ti.static(self.fluid_model.solid_in_density):
            own -= self.fluid_model.solid[i]  # stored by this step's density pass
        escaped = False
        for d in ti.static(range(self.dim)):
            if ti.static(not self.domain.periodic[d]):
                lo = self.domain.lower[d] - self.escape_tol
                hi = self.domain.upper[d] + self.escape_tol
                if ps.x[i][d] < lo or ps.x[i][d] > hi:
                    escaped = True
        s[B_VMAX] = ti.max(s[B_VMAX], ps.v[i].norm())
        s[B_AMAX] = ti.max(s[B_AMAX], ps.a[i].norm())
        s[B_DENS] = ti.max(s[B_DENS], ti.abs(r / self.der.rho0 - 1.0))
        s[B_RHOMAX] = ti.max(s[B_RHOMAX], own / self.der.rho0)
        s[B_BAD] += ti.select(finite, 0.0, 1.0)
        s[B_OUT] += ti.select(escaped, 1.0, 0.0)
        return s

    @ti.func
    def add(self, s):
        """A block's numbers into the step's: one atomic per block and statistic
        (per-particle atomics on 7 shared words contend across threads)."""
        ti.atomic_max(self._stats[None][S_VMAX], s[B_VMAX])
        ti.atomic_max(self._stats[None][S_AMAX], s[B_AMAX])
        ti.atomic_max(self._stats[None][S_DENS], s[B_DENS])
        ti.atomic_max(self._stats[None][S_RHOMAX], s[B_RHOMAX])
        ti.atomic_add(self._stats[None][S_BAD], s[B_BAD])
        ti.atomic_add(self._stats[None][S_OUT], s[B_OUT])

    @ti.func
    def clear(self):
        """The step's numbers, none seen yet (before the kick and :meth:`measure`)."""
        self._stats[None] = ti.Vector.zero(ti.f32, N_STATS)

    @ti.func
    def measure(self, fluid_done: ti.template()):
        """Per-step health numbers into ``_stats`` (max speed, accel, density error...),
        cleared before (:meth:`clear`).

        Reduced per block of particles in registers, then :meth:`add`; the blocks span
        the CPU threads (``blocks.reduce_blocks``), and maxima and counts do not depend
        on the grouping. ``fluid_done`` (static): the fused kick took the fluid's
        (``Integrator.kick``), so only the body particles are left.
        """
        ps = self.ps
        lo = ti.static(ps.n_fluid if fluid_done else 0)
        if ti.static(not fluid_done or ps.n_body > 0):
            count, size = ti.static(reduce_blocks(ps.n - lo))
            for blk in range(count):
                s = self.zero()
                for i in range(lo + blk * size, ti.min(lo + (blk + 1) * size, ps.n)):
                    if ps.kind[i] == FLUID:
                        s = self.fluid(i, s)
                    elif ps.kind[i] != WALL:  # a body particle: its motion only
                        s[B_VMAX] = ti.max(s[B_VMAX], ps.v[i].norm())
                        s[B_BAD] += ti.select(self._finite(i), 0.0, 1.0)
                self.add(s)
        if ti.static(self.bodies.active):
            self._stretch[None] = 0.0
            self.bodies.max_stretch(self._stretch)
            self._stats[None][S_STRETCH] = self._stretch[None]


def check_health(
    s: StepStats, step: int, t: float, dt: float, scene: Scene, der: Derived, stretch_limit: float
) -> None:
    """Raise :class:`SimulationError` if the step that gave ``s`` went unstable (the
    messages are written only then: this runs after every step)."""
    fired = (
        s.non_finite or not math.isfinite(s.max_speed) or not math.isfinite(s.max_accel),
        s.escaped,
        s.max_density_ratio > scene.run.max_density_ratio,
        dt and dt < scene.time.dt_min,
        s.max_stretch > stretch_limit,
    )
    first = next((k for k, f in enumerate(fired) if f), None)
    if first is not None:
        raise SimulationError(step, t, *_health_messages(s, dt, scene, der)[first])


def _health_messages(s: StepStats, dt: float, scene: Scene, der: Derived) -> list:
    """(check, hint) of each health check, in :func:`check_health`'s order."""
    ratio, cfl, c0 = s.max_density_ratio, scene.time.cfl, der.c0
    return [
        (
            f"NaN or inf in {s.non_finite} particles",
            f"The time step is too large for the forces: lower time.cfl (now {cfl}) or "
            f"raise sph.sound_speed (c0 = {c0:g} m/s).",
        ),
        (
            f"{s.escaped} fluid particles left the domain",
            "Particles tunnelled through a wall: lower time.cfl, raise c0, or add wall "
            "layers (domain.walls.layers).",
        ),
        (
            f"density ratio rho/rho0 reached {ratio:.3g} (bound {scene.run.max_density_ratio})",
            f"The fluid is compressing: raise c0 (now {c0:g} m/s) or lower time.cfl (now {cfl}).",
        ),
        (
            f"time step collapsed to {dt:.3g} s (floor {scene.time.dt_min:g} s)",
            "Accelerations are exploding: lower the spring stiffness or the gait "
            "amplitude, or raise c0.",
        ),
        (
            f"a metaball link stretched by {s.max_stretch:.0%}",
            "The springs are too soft for the fluid forces: raise bodies.N.stiffness, or "
            "lower the gait amplitude.",
        ),
    ]


@ti.data_oriented
class Vorticity:
    """The 2D vorticity omega_z of every fluid particle (0 elsewhere, and in 3D)."""

    def __init__(self, ps, grid, kernel, fluid) -> None:
        self.ps, self.grid, self.kernel, self.fluid, self.dim = ps, grid, kernel, fluid, ps.dim
        self.omega = ti.field(ti.f32, ps.n)  # omega_z, 1/s, in the current sorted order

    @ti.func
    def _task(self, i, j, nb: ti.template(), rij, r, acc: ti.template(), fluid_j: ti.template()):
        g = self.kernel.grad(rij, r)
        dv = nb["v"] - self.ps.v[i]  # zero for j = i
        w = self.fluid.mass_of(j, fluid_j) / nb["rho"] * (dv[1] * g[0] - dv[0] * g[1])
        if ti.static(not fluid_j):
            w = ti.select(self.ps.kind[j] == FLUID, w, 0.0)
        acc += w

    @ti.kernel
    def compute(self):
        for i in range(self.ps.n):
            q = 0.0
            if ti.static(self.dim == 2):
                if self.ps.kind[i] == FLUID:
                    self.grid.for_each_neighbour(i, self._task, q, ("v", "rho"))
            self.omega[i] = q

    def by_pid(self) -> np.ndarray:
        """omega_z of every particle now, in original-id order, 1/s."""
        self.compute()
        out = np.empty(self.ps.n, dtype=np.float32)
        out[self.ps.pid.to_numpy()] = self.omega.to_numpy()
        return out
