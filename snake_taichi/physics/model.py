"""The model: one scene's particles, grid, fluid, bodies and integrator, stepped in time.

>>> from snake_taichi import load_scene, Simulation
>>> sim = Simulation(load_scene("scenes/fluid_box.toml"))   # doctest: +SKIP
>>> sim.advance(0.1); x = sim.positions()                   # doctest: +SKIP
"""

import math
from collections.abc import Mapping

import numpy as np
import taichi as ti

from ..config.derived import VISCOUS_DT, derive
from ..config.schema import Scene
from ..setup.chain import make_chain
from ..setup.layout import build_layout
from ..setup.metaballs import metaball_columns
from . import backend, state
from .bodies import Bodies
from .diagnostics import Health, StepStats, Vorticity, check_health
from .domain import Domain
from .fluid import PAIR_FIELDS, FluidModel
from .integrator import Integrator
from .kernels import Kernel
from .neighbours import Grid
from .particles import BODY, FLUID, WALL, Particles
from .readout import FieldBlock
from .sampling import Sampler


def list_capacity(dim: int, reach: float) -> int:
    """Neighbour-list slots per particle: 1.5 times the particles a lattice of unit
    spacing puts within ``reach`` spacings, plus 8 (compression, boundaries)."""
    ball = {1: 2.0 * reach, 2: math.pi * reach**2, 3: 4.0 / 3.0 * math.pi * reach**3}[dim]
    return int(1.5 * ball) + 8


@ti.data_oriented
class Simulation:
    """A scene's state and its time stepping. Allocates fields on construction."""

    def __init__(
        self, scene: Scene, arch: str = "cpu", threads: int = 0, staged: bool | None = None
    ) -> None:
        """``staged``: the CPU's pair loops (staged copies, each fluid pair once); by
        default on ``ti.cpu`` only. False runs the GPU backends' loops on any arch."""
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
        self._readouts: dict[tuple[str, ...], FieldBlock] = {}  # metaballs(): one per key set
        self._state_blocks = None  # get_state, set_state: state.blocks
        self.n_fluid = layout.count(FLUID)
        self.n_wall = layout.count(WALL)
        self.n_body_particles = layout.count(BODY)
        self.ps = Particles(layout.n, self.dim, self.n_fluid, self.n_wall, self.n_body_particles)
        self.ps.load(layout)
        self.kernel = Kernel(scene.sph.kernel, self.dim, self.der.h)
        self.domain = Domain(scene)
        periodic = self.domain.periodic
        skin = scene.sph.neighbour_skin
        self.grid = Grid(
            self.ps,
            layout.grid_lower,
            layout.grid_upper,
            self.der.support,
            periodic,
            skin=skin,
            cap=list_capacity(self.dim, self.der.support * (1.0 + skin) / self.der.dx),
            # the CPU's gathers are slow (neighbours/traversal.py); GPUs' are not
            staged=arch == "cpu" if staged is None else staged,
            fields=PAIR_FIELDS,
        )
        self.fluid = FluidModel(scene, self.der, self.ps, self.grid, self.kernel)
        self.bodies = Bodies(scene, self.der, layout, self.ps, self.kernel, self.domain)
        if self.bodies.has_kernel:
            self.fluid.attach_kernel_bodies(self.bodies)
        # the body particles' pressure forces, on request (``metaballs``)
        self._fbp = ti.Vector.field(self.dim, ti.f32, self.ps.n if self.bodies.active else 1)
        self.integrator = Integrator(
            scene, self.ps, self.domain, self.fluid.transport_a, fused=self.grid.staged
        )
        self.health = Health(self.der, self.ps, self.fluid, self.bodies, self.domain)
        self._vorticity = Vorticity(self.ps, self.grid, self.kernel, self.fluid)
        self._sampler = Sampler(self.ps, self.kernel, self.domain)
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

    # The step is three kernels rather than one fused kernel (four on the steps that
    # rebuild the neighbour lists): the forces kernel is shared with _refresh, so
    # Taichi's Python frontend (which runs even on an offline cache hit, to compute the
    # cache key) transforms the force code, the largest, once at every start rather
    # than twice; the extra launches cost microseconds.
    @ti.kernel
    def _drift_kernel(self, dt: ti.f32, t: ti.f32):
        """Velocity Verlet, steps 1-2: half kick and drift (fluid and metaballs), then
        how far particles have moved since the neighbour lists were built."""
        # the CPU's: the displacement in the drift's and the placement's passes (walls
        # do not move)
        fused = ti.static(self.integrator.fused)
        if ti.static(fused):
            self.grid.moved[None] = 0.0
        self.integrator.kick_drift(dt, self.grid)
        if ti.static(self.bodies.active):
            self.bodies.kick(0.5 * dt)
            self.bodies.drift(dt, t)
            self.bodies.place_particles(self.grid, fused)
            if ti.static(self.bodies.has_skin):
                self.bodies.refresh_volumes(self.grid)
        if ti.static(not fused):  # fused: the fluid's and the bodies' taken above
            self.grid.displacement_stage()

    @ti.kernel
    def _rebuild_kernel(self):
        """Sort by cell, reorder and rebuild the neighbour lists (boundary particles placed)."""
        if ti.static(self.bodies.active):
            self.bodies.place_particles(self.grid, False)
        self.grid.rebuild_stage()
        if ti.static(self.bodies.has_skin):  # again: the cells may be new to a moved body
            self.bodies.refresh_volumes(self.grid)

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
        self.health.clear()
        self.integrator.kick(0.5 * dt, damp, centre, dt, self.health)  # CPU: the fluid's health
        if ti.static(self.bodies.active):
            self.bodies.kick(0.5 * dt)
        self.health.measure(ti.static(self.integrator.fused))

    @ti.kernel
    def _pressure_kernel(self):
        """The pressure part of the fluid forces and torques on the metaballs now."""
        self.fluid.pressure_reactions(self._fbp)
        self.bodies.pressure_forces(self._fbp)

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
        self._drift_kernel(dt, self.t + dt)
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
        return self.health.read()

    def check(self) -> None:
        """Raise :class:`SimulationError` if the last step went unstable."""
        check_health(
            self.stats, self.steps, self.t, self.dt, self.scene, self.der, self.bodies.stretch_limit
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

    def copy_by_pid(self, name: str, target, fluid_only: bool = False) -> None:
        """Particle field ``name`` (``x``, ``v``, ``rho`` or ``p``) into ``target``, a
        Taichi field of shape (N,) and its type, in original-id order: what
        :meth:`positions` and its kin give, without a trip through numpy (a renderer's
        read of every frame). ``fluid_only``: the fluid particles' entries alone, the
        others' left as they were (a 3D frame draws the fluid only)."""
        if name not in ("x", "v", "rho", "p"):
            raise ValueError(f"copy_by_pid: {name!r} is not one of x, v, rho, p")
        self.ps.copy_by_pid(name, target, fluid_only)

    def kinds(self) -> np.ndarray:
        """(N,) particle kinds: 0 fluid, 1 wall, 2 metaball boundary."""
        return self.ps.numpy_by_pid("kind")

    def masses(self) -> np.ndarray:
        """(N,) particle masses, kg."""
        return self.ps.numpy_by_pid("mass")

    def accelerations(self) -> np.ndarray:
        """(N, dim) accelerations of the last force evaluation, m/s^2."""
        return self.ps.numpy_by_pid("a")

    def get_state(self) -> dict[str, np.ndarray]:
        """The exact state as arrays (:mod:`~snake_taichi.physics.state`): what a
        checkpoint holds."""
        return state.get_state(self)

    def set_state(self, arrays: Mapping[str, np.ndarray]) -> None:
        """Restore :meth:`get_state`'s arrays; the run continues bit for bit."""
        state.set_state(self, arrays)

    def set_gait(self, scene: Scene) -> None:
        """Swim on with the gaits of ``scene``: this scene with other ``[bodies.gait]``
        values (validated, as :func:`~snake_taichi.config.load_scene` gives it). Only the
        gait's columns change: the state, the mode and the start ramp stay."""
        if len(scene.bodies) != len(self.scene.bodies):
            raise ValueError("set_gait needs the same bodies, with other gait values")
        if self.bodies.active:
            chains = [make_chain(b, self.der.mass) for b in scene.bodies]
            cols, _ = metaball_columns(chains, self.der, self.layout.owner, self.layout.link)
            self.bodies.set_gait_columns(cols)
        self.scene = scene

    def vorticity(self) -> np.ndarray:
        """(N,) vorticity omega_z of the fluid particles (0 elsewhere, and in 3D), 1/s."""
        return self._vorticity.by_pid()

    def sample(self, points: np.ndarray) -> dict[str, np.ndarray]:
        """The fluid's p, rho and v at ``points`` (P, dim), Shepard-normalised SPH
        interpolation (:mod:`~snake_taichi.physics.sampling`), with the ``weight``."""
        return self._sampler.sample(points)

    @property
    def n_particles(self) -> int:
        """Number of particles of every kind."""
        return self.ps.n

    def metaballs(self, parts: bool = False) -> dict[str, np.ndarray]:
        """Metaball state: centres X, velocities V, fluid force Ff, the fluid's torque
        tau about each centre, actuation Fa, angle phi, omega, mass M, radius R (in 3D
        phi is the orientation quaternion (w, x, y, z), omega and tau vectors), and the
        heading hold's turning curvature hold_kappa at each joint now (1/m). With
        ``parts`` also Ff_p and tau_p, their pressure parts (Ff - Ff_p is the viscous
        part), recomputed now: a kernel that the frames and most callers need not
        compile."""
        vectors, scalars = ["X", "V", "Ff", "Fa"], ["phi", "omega", "tau", "M", "R", "hold_kappa"]
        if parts:
            vectors.append("Ff_p")
            scalars.append("tau_p")
        if not self.bodies.active:  # every key, with no metaballs
            return {k: np.zeros((0, self.dim)) for k in vectors} | {k: np.zeros(0) for k in scalars}
        if parts:
            self._pressure_kernel()
        names = tuple(vectors + scalars)
        if names not in self._readouts:  # one kernel reads them all (physics/readout.py)
            self._readouts[names] = FieldBlock({k: getattr(self.bodies, k) for k in names})
        return {k: a.astype(np.float64) for k, a in self._readouts[names].read().items()}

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
            spin = mb["omega"].reshape(len(inertia), -1)  # (n, 1) in 2D, (n, 3) in 3D
            ke += 0.5 * float(np.sum(inertia[:, None] * spin**2))
            mom = mom + np.sum(mb["M"][:, None] * mb["V"], axis=0)
            mass += float(np.sum(mb["M"]))
        out = {"kinetic_energy": ke, "mass": mass}
        for a, name in enumerate("xyz"[: self.dim]):
            out[f"momentum_{name}"] = float(mom[a])
        return out
