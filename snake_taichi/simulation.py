"""The model: one scene's particles, grid, fluid, bodies and integrator, stepped in time.

>>> from snake_taichi import load_scene, Simulation
>>> sim = Simulation(load_scene("scenes/fluid_box.toml"))   # doctest: +SKIP
>>> sim.advance(0.1); x = sim.positions()                   # doctest: +SKIP
"""

import math
from dataclasses import dataclass

import numpy as np
import taichi as ti

from . import backend
from .bodies import Bodies
from .derived import VISCOUS_DT, derive
from .fluid import FluidModel
from .grid import Grid
from .integrator import Integrator
from .kernels import Kernel
from .layout import build_layout
from .particles import BODY, FLUID, WALL, Particles
from .schema import WALL_NAMES, Scene

# indices into the per-step statistics
S_VMAX, S_AMAX, S_DENS, S_BAD, S_OUT, S_STRETCH, S_RHOMAX = range(7)
N_STATS = 7
STATS_BLOCK = 1024  # particles per block of the health-number reduction


class SimulationError(RuntimeError):
    """A numerical failure detected by the per-step checks (exit status 3)."""

    def __init__(self, step: int, t: float, check: str, hint: str) -> None:
        super().__init__(f"step {step}, t = {t:.6g} s: {check}. {hint}")
        self.step, self.t, self.check, self.hint = step, t, check, hint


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


def list_capacity(dim: int, reach: float) -> int:
    """Neighbour-list slots per particle: 1.5 times the particles a lattice of unit
    spacing puts within ``reach`` spacings, plus 8 (compression, boundaries)."""
    ball = {1: 2.0 * reach, 2: math.pi * reach**2, 3: 4.0 / 3.0 * math.pi * reach**3}[dim]
    return int(1.5 * ball) + 8


@ti.data_oriented
class Simulation:
    """A scene's state and its time stepping. Allocates fields on construction."""

    def __init__(self, scene: Scene, arch: str = "cpu", threads: int = 0) -> None:
        backend.init(arch, threads)
        self.scene, self.der = scene, derive(scene)
        self.dim = scene.dim
        layout = build_layout(scene, self.der)
        if layout.n == 0:  # no fluid and no walls: one inert wall particle keeps fields non-empty
            layout.x = np.asarray([layout.grid_lower], dtype=np.float64)
            layout.v = np.zeros((1, self.dim))
            layout.offset = np.zeros((1, self.dim))
            layout.rho = np.asarray([self.der.rho0])
            layout.kind = np.asarray([WALL], dtype=np.int32)
            layout.mass = np.asarray([self.der.mass])
            layout.owner = np.asarray([-1], dtype=np.int32)
            layout.link = np.asarray([-1], dtype=np.int32)
        self.layout = layout
        self.n_fluid = layout.count(FLUID)
        self.n_wall = layout.count(WALL)
        self.n_body_particles = layout.count(BODY)
        self.ps = Particles(layout.n, self.dim)
        self.ps.load(layout)
        self.kernel = Kernel(scene.sph.kernel, self.dim, self.der.h)
        walls = scene.domain.walls
        periodic = tuple(getattr(walls, WALL_NAMES[2 * a]) == "periodic" for a in range(self.dim))
        skin = scene.sph.neighbour_skin
        self.grid = Grid(
            self.ps,
            layout.grid_lower,
            layout.grid_upper,
            self.der.support,
            periodic,
            skin=skin,
            cap=list_capacity(self.dim, self.der.support * (1.0 + skin) / self.der.dx),
            staged=arch == "cpu",  # the CPU's gathers are slow (grid.py); GPUs' are not
        )
        self.fluid = FluidModel(scene, self.der, self.ps, self.grid, self.kernel)
        self.bodies = Bodies(scene, self.der, layout, self.ps, self.kernel)
        if self.bodies.has_kernel:
            self.fluid.attach_kernel_bodies(self.bodies)
        self.integrator = Integrator(scene, self.ps)
        self.lower, self.upper = tuple(scene.domain.lower), tuple(scene.domain.upper)
        self.modes = tuple(getattr(walls, WALL_NAMES[i]) for i in range(2 * self.dim))
        self.escape_tol = float(self.der.dx)
        # one vector, so that reading it back is one host access (to_numpy: a kernel launch)
        self._stats = ti.Vector.field(N_STATS, ti.f32, ())
        self._stretch = ti.field(ti.f32, ())
        self.t = 0.0
        self.steps = 0
        self.dt = 0.0
        self.rebuilds = 0  # neighbour-list rebuilds so far
        self._refresh(0.0)

    # ------------------------------------------------------------ stepping
    @ti.func
    def _forces_stage(self, t, dt):
        """Density, pressure and forces at the current positions (lists up to date)."""
        self.fluid.update_density(dt)
        self.fluid.update_forces()
        if ti.static(self.bodies.active):
            self.bodies.update_forces(t)

    @ti.func
    def _measure_stage(self):
        """Per-step health numbers into ``_stats`` (max speed, accel, density error...).

        Reduced per block of STATS_BLOCK particles in registers, then one atomic per
        block and statistic (per-particle atomics on 7 shared words contend across threads).
        """
        ps = self.ps
        self._stats[None] = ti.Vector.zero(ti.f32, N_STATS)
        for blk in range((ps.n + STATS_BLOCK - 1) // STATS_BLOCK):
            vmax, amax, dens, rhomax, bad, out = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
            for i in range(blk * STATS_BLOCK, ti.min((blk + 1) * STATS_BLOCK, ps.n)):
                if ps.kind[i] != WALL:
                    v, a = ps.v[i], ps.a[i]
                    finite = True
                    for d in ti.static(range(self.dim)):
                        xd, vd = ps.x[i][d], v[d]
                        if not (xd == xd and vd == vd) or ti.abs(xd) + ti.abs(vd) > 1e30:
                            finite = False
                    if ps.kind[i] == FLUID:
                        r = ps.rho[i]
                        if not (r == r) or ti.abs(r) > 1e30:
                            finite = False
                        dens = ti.max(dens, ti.abs(r / self.der.rho0 - 1.0))
                        own = r  # the fluid's own density: kernel-mode metaballs' solid removed
                        if ti.static(self.fluid.solid_in_density):
                            own -= self.fluid.solid[i]  # stored by this step's density pass
                        rhomax = ti.max(rhomax, own / self.der.rho0)
                        amax = ti.max(amax, a.norm())
                        escaped = False
                        for d in ti.static(range(self.dim)):
                            if ti.static(self.modes[2 * d] != "periodic"):
                                lo = self.lower[d] - self.escape_tol
                                hi = self.upper[d] + self.escape_tol
                                if ps.x[i][d] < lo or ps.x[i][d] > hi:
                                    escaped = True
                        if escaped:
                            out += 1.0
                    if not finite:
                        bad += 1.0
                    vmax = ti.max(vmax, v.norm())
            ti.atomic_max(self._stats[None][S_VMAX], vmax)
            ti.atomic_max(self._stats[None][S_AMAX], amax)
            ti.atomic_max(self._stats[None][S_DENS], dens)
            ti.atomic_max(self._stats[None][S_RHOMAX], rhomax)
            ti.atomic_add(self._stats[None][S_BAD], bad)
            ti.atomic_add(self._stats[None][S_OUT], out)
        if ti.static(self.bodies.active):
            self._stretch[None] = 0.0
            self.bodies.max_stretch(self._stretch)
            self._stats[None][S_STRETCH] = self._stretch[None]

    # The step is three kernels rather than one fused kernel (four on the steps that
    # rebuild the neighbour lists): the forces kernel is shared with _refresh, so
    # Taichi's Python frontend (which runs even on an offline cache hit, to compute the
    # cache key) transforms the force code once, not twice. That saves ~1.8 s of warm
    # start; the extra launches cost microseconds.
    @ti.kernel
    def _drift_kernel(self, dt: ti.f32):
        """Velocity Verlet, steps 1-2: half kick and drift (fluid and metaballs), then
        how far particles have moved since the neighbour lists were built."""
        self.integrator.kick_drift(dt)
        if ti.static(self.bodies.active):
            self.bodies.kick(0.5 * dt)
            self.bodies.drift(dt)
            self.bodies.place_particles()
        self.grid.displacement_stage()

    @ti.kernel
    def _rebuild_kernel(self):
        """Sort by cell, reorder and rebuild the neighbour lists (boundary particles placed)."""
        if ti.static(self.bodies.active):
            self.bodies.place_particles()
        self.grid.rebuild_stage()

    @ti.kernel
    def _forces_kernel(self, t: ti.f32, dt: ti.f32):
        """Step 3: forces at the new positions (density drifted by dt)."""
        self._forces_stage(t, dt)

    @ti.kernel
    def _finish_kernel(self, dt: ti.f32, damp: ti.f32):
        """Step 4: half kick (none for dt = 0), then the health numbers."""
        centre = 0.0
        if ti.static(self.integrator.sponge):
            centre = self.bodies.centre_x()
        self.integrator.kick(0.5 * dt, damp, centre, dt)
        if ti.static(self.bodies.active):
            self.bodies.kick(0.5 * dt)
        self._measure_stage()

    def _rebuild(self) -> None:
        self._rebuild_kernel()
        self.rebuilds += 1
        self._rebuild_due = False

    def state_changed(self) -> None:
        """Call after writing particle state directly: the next step rebuilds the lists."""
        self._rebuild_due = True

    def _refresh(self, t: float) -> None:
        """Recompute forces (and stats) at the current positions, e.g. after editing state."""
        self._rebuild()
        self._forces_kernel(t, 0.0)
        self._finish_kernel(0.0, 1.0)
        self.stats = self._read_stats()

    def next_dt(self) -> float:
        """Fixed dt, or the adaptive limit from acoustic CFL, viscous, force and spring bounds."""
        if self.scene.time.dt > 0:
            return self.scene.time.dt
        der = self.der
        dt = self.scene.time.cfl * der.h / (der.c0 + self.stats.max_speed)
        if der.nu > 0:
            dt = min(dt, VISCOUS_DT * der.h * der.h / der.nu)
        if self.stats.max_accel > 0:
            dt = min(dt, self.scene.time.cfl * math.sqrt(der.h / self.stats.max_accel))
        return min(dt, self.bodies.dt_limit())

    def step(self) -> float:
        """Advance one velocity-Verlet step; returns the dt taken."""
        dt = self.next_dt()
        tm = self.scene.time
        damping = tm.damping > 0 and self.t < tm.damping_until
        damp = 1.0 / (1.0 + dt / tm.damping) if damping else 1.0
        self._drift_kernel(dt)
        if self._rebuild_due or self.grid.needs_rebuild():
            self._rebuild()
        self._forces_kernel(self.t + dt, dt)
        self._finish_kernel(dt, damp)
        self.t += dt
        self.steps += 1
        self.dt = dt
        self.stats = self._read_stats()
        return dt

    def advance(self, duration: float) -> None:
        """Step until ``duration`` more simulated seconds have passed."""
        end = self.t + duration
        while self.t < end - 1e-12:
            self.step()

    # ------------------------------------------------------------ checks
    def _read_stats(self) -> StepStats:
        return stats_from(self._stats[None].to_list())

    def check(self) -> None:
        """Raise :class:`SimulationError` if the last step went unstable."""
        s, scene = self.stats, self.scene
        where = (self.steps, self.t)
        if s.non_finite or not math.isfinite(s.max_speed) or not math.isfinite(s.max_accel):
            raise SimulationError(
                *where,
                f"NaN or inf in {s.non_finite} particles",
                f"The time step is too large for the forces: lower time.cfl "
                f"(now {scene.time.cfl}) or raise sph.sound_speed (c0 = "
                f"{self.der.c0:g} m/s).",
            )
        if s.escaped:
            raise SimulationError(
                *where,
                f"{s.escaped} fluid particles left the domain",
                "Particles tunnelled through a wall: lower time.cfl, raise "
                "c0, or add wall layers (domain.walls.layers).",
            )
        ratio = s.max_density_ratio
        if ratio > scene.run.max_density_ratio:
            raise SimulationError(
                *where,
                f"density ratio rho/rho0 reached {ratio:.3g} (bound {scene.run.max_density_ratio})",
                f"The fluid is compressing: raise c0 (now {self.der.c0:g} m/s) "
                f"or lower time.cfl (now {scene.time.cfl}).",
            )
        if self.dt and self.dt < scene.time.dt_min:
            raise SimulationError(
                *where,
                f"time step collapsed to {self.dt:.3g} s (floor {scene.time.dt_min:g} s)",
                "Accelerations are exploding: lower the spring stiffness or "
                "the gait amplitude, or raise c0.",
            )
        if s.max_stretch > self.bodies.stretch_limit:
            raise SimulationError(
                *where,
                f"a metaball link stretched by {s.max_stretch:.0%}",
                "The springs are too soft for the fluid forces: raise "
                "bodies.N.stiffness, or lower the gait amplitude.",
            )

    # ------------------------------------------------------------ numpy views (pid order)
    def positions(self) -> np.ndarray:
        """(N, dim) positions of all particles, in original-id order, m."""
        return self.ps.numpy_by_pid("x")

    def velocities(self) -> np.ndarray:
        """(N, dim) velocities, m/s."""
        return self.ps.numpy_by_pid("v")

    def densities(self) -> np.ndarray:
        """(N,) densities, kg/m^dim."""
        return self.ps.numpy_by_pid("rho")

    def pressures(self) -> np.ndarray:
        """(N,) pressures, Pa."""
        return self.ps.numpy_by_pid("p")

    def kinds(self) -> np.ndarray:
        """(N,) particle kinds: 0 fluid, 1 wall, 2 metaball boundary."""
        return self.ps.numpy_by_pid("kind")

    def masses(self) -> np.ndarray:
        """(N,) particle masses, kg."""
        return self.ps.numpy_by_pid("mass")

    def accelerations(self) -> np.ndarray:
        """(N, dim) accelerations of the last force evaluation, m/s^2."""
        return self.ps.numpy_by_pid("a")

    def metaballs(self) -> dict[str, np.ndarray]:
        """Metaball state: centres X, velocities V, fluid force Ff, actuation Fa, angle phi."""
        if not self.bodies.active:
            return {k: np.zeros((0, self.dim)) for k in ("X", "V", "Ff", "Fa")}
        b = self.bodies
        return {
            "X": b.X.to_numpy().astype(np.float64),
            "V": b.V.to_numpy().astype(np.float64),
            "Ff": b.Ff.to_numpy().astype(np.float64),
            "Fa": b.Fa.to_numpy().astype(np.float64),
            "phi": b.phi.to_numpy().astype(np.float64),
            "omega": b.omega.to_numpy().astype(np.float64),
            "M": b.M.to_numpy().astype(np.float64),
            "R": b.R.to_numpy().astype(np.float64),
        }

    def totals(self) -> dict[str, float]:
        """Kinetic energy (J), momentum (kg m/s) per axis and mass (kg) of fluid plus bodies."""
        kinds = self.ps.kind.to_numpy()
        fl = kinds == FLUID
        v = self.ps.v.to_numpy()[fl].astype(np.float64)
        m = self.ps.mass.to_numpy()[fl].astype(np.float64)
        ke = 0.5 * float(np.sum(m * np.sum(v * v, axis=1)))
        mom = np.sum(m[:, None] * v, axis=0)
        mass = float(np.sum(m))
        if self.bodies.active:
            mb = self.metaballs()
            ke += 0.5 * float(np.sum(mb["M"] * np.sum(mb["V"] ** 2, axis=1)))
            inertia = self.bodies.I.to_numpy().astype(np.float64)
            ke += 0.5 * float(np.sum(inertia * mb["omega"] ** 2))
            mom = mom + np.sum(mb["M"][:, None] * mb["V"], axis=0)
            mass += float(np.sum(mb["M"]))
        out = {"kinetic_energy": ke, "mass": mass}
        for a, name in enumerate("xyz"[: self.dim]):
            out[f"momentum_{name}"] = float(mom[a])
        return out
