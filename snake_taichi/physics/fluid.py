"""Fluid forces: density, equation of state and pair accelerations (the walls' and
boundary particles' extrapolated state: physics/boundary_state.py).

Sources (see docs/physics.md for the full list and the deviations from the paper):
- density by summation rho_i = sum_j m_j W_ij (paper, eq. 2);
- continuity d rho_i/dt = sum_j m_j (v_i - v_j) . grad_i W_ij (Monaghan 1992, eq. 4.3)
  with delta-SPH diffusion (Molteni & Colagrossi 2009, eq. 8) of the departure from
  hydrostatics (Fourtakas, Dominguez, Vacondio & Rogers 2019);
- Tait equation P = P0 [(rho/rho0)^gamma - 1] + P_b, P0 = rho0 c0^2 / gamma (paper; Monaghan
  1994), with an optional background pressure P_b (Morris, Fox & Zhu 1997, section 3.2);
- symmetric pressure force -m_j (P_i/rho_i^2 + P_j/rho_j^2) grad_i W_ij (paper, eq. 4);
- artificial viscosity Pi_ij (Monaghan 1992, eq. 4.2);
- laminar viscosity (Morris, Fox & Zhu 1997, eq. 8);
- wall particles: pressure, density and no-slip velocity extrapolated from the fluid
  (Adami, Hu & Adams 2012, eqs. 22-27);
- the transport velocity (Adami, Hu & Adams 2013; physics/transport.py);
- metaball boundary particles: volume-weighted density and pressure force
  (Akinci et al. 2012, eqs. 5 and 10), the pressure mirrored from the fluid particle
  or extrapolated from the fluid around the boundary particle (Adami 2012, eq. 27).
"""

import taichi as ti

from ..config.derived import Derived
from ..config.schema import Scene
from .boundary_state import BoundaryState
from .kernels import Kernel
from .neighbours import HEAVY_LANES, LIGHT_LANES, Grid
from .particles import BODY, FLUID, WALL, Particles
from .transport import TransportVelocity

ETA2 = 0.01  # eta^2 / h^2 regularising 1/r^2 (Monaghan 1992; Morris 1997)
# the neighbour fields each pass reads (Grid.source names)
CONTINUITY_FIELDS = ("v", "rho")
FORCE_FIELDS = ("rho", "pr", "vw")
# every field a pair task of the fluid (or the renderer's vorticity) reads of j
PAIR_FIELDS = ("v", "vw", "rho", "pr", "p")


@ti.data_oriented
class FluidModel(BoundaryState):
    """Weakly compressible SPH on the shared particle set."""

    def __init__(
        self, scene: Scene, der: Derived, ps: Particles, grid: Grid, kernel: Kernel
    ) -> None:
        self.ps, self.grid, self.kernel = ps, grid, kernel
        self.dim = der.dim
        self.h, self.c0, self.rho0, self.p0 = der.h, der.c0, der.rho0, der.p0
        self.gamma, self.inv_gamma = der.gamma, 1.0 / der.gamma
        self.alpha, self.nu = scene.sph.alpha, der.nu
        self.eta2 = ETA2 * der.h * der.h
        self.m0 = der.mass  # every fluid particle's mass (and every wall particle's), kg
        self.continuity = scene.sph.density == "continuity"
        self.delta = scene.sph.delta
        self.clamp = scene.sph.clamp_negative_pressure
        self.pb = scene.sph.background_pressure  # Pa
        self.no_slip = scene.domain.walls.slip == "no_slip"
        self.body_no_slip = scene.sph.body_velocity == "extrapolated"
        # the boundary particles' own pressure, extrapolated from the fluid (as the walls')
        self.body_extrapolated = scene.sph.body_pressure == "extrapolated"
        self.body_suction = scene.sph.body_suction  # the mirrored pressure's floor, Pa
        # with it, each boundary particle's velocity at the last force stage, by pid:
        # its change over the step is the rim's acceleration, which eq. 27 takes
        self.rim_v = ti.Vector.field(der.dim, ti.f32, ps.n if self.body_extrapolated else 1)
        # the transport velocity's acceleration of each fluid particle, by pid
        self.transport = TransportVelocity(scene, der, ps, grid, kernel)
        self.transport_a = self.transport.a
        self.gravity = tuple(float(g) for g in scene.sph.gravity)
        self.hydro = der.rho0 / (der.c0 * der.c0)  # d rho / d p at rest, s^2/m^2
        self.bodies = None  # kernel-coupled metaballs: adds kernel_density(i), kernel_accel(i)
        self.has_kernel_bodies = False
        self.solid = None  # their density share at each fluid particle (summation only)

    def attach_kernel_bodies(self, bodies) -> None:
        """Let kernel-mode metaballs act on the fluid (density share and pair forces)."""
        self.bodies, self.has_kernel_bodies = bodies, True
        if self.solid_in_density:
            self.solid = ti.field(ti.f32, self.ps.n)  # kg/m^dim, valid in the current order

    @property
    def solid_in_density(self) -> bool:
        """Whether rho includes kernel-mode metaballs' solid share (summation density only)."""
        return self.has_kernel_bodies and not self.continuity

    @ti.func
    def g_vec(self):
        """Gravity, m/s^2."""
        return ti.Vector(self.gravity, dt=ti.f32)

    # ------------------------------------------------------------ equation of state
    @ti.func
    def pressure(self, rho: ti.f32) -> ti.f32:
        """Tait equation of state plus the background pressure P_b (Morris et al. 1997)."""
        p = self.p0 * ((rho / self.rho0) ** self.gamma - 1.0) + self.pb
        if ti.static(self.clamp):
            p = ti.max(p, 0.0)
        return p

    # ------------------------------------------------------------ density
    @ti.func
    def mass_of(self, j, fluid_j: ti.template()):
        """m_j, kg: the fluid particle mass when j is known to be fluid (not gathered)."""
        m = self.m0
        if ti.static(not fluid_j):
            m = self.ps.mass[j]
        return m

    @ti.func
    def _sum_task(
        self, i, j, nb: ti.template(), rij, r, acc: ti.template(), fluid_j: ti.template()
    ):
        acc += self.mass_of(j, fluid_j) * self.kernel.w(r)

    @ti.func
    def _continuity_visit(self, i, part: ti.template()):
        d = 0.0
        self.grid.for_each_pair_staged(
            i, self._continuity_task, d, CONTINUITY_FIELDS, HEAVY_LANES, self.ps.drho, 0, part
        )
        # partners may have added to drho[i] already; a plain read and write, since
        # ``+=`` on a field outside the loop over its own index is an atomic
        self.ps.drho[i] = self.ps.drho[i] + d

    @ti.func
    def _sum_visit(self, i, part: ti.template()):
        # every pair from both ends: evaluated once, the cheap kernel sum was no faster
        rho = 0.0
        self.grid.for_each_neighbour_staged(i, self._sum_task, rho, (), LIGHT_LANES)
        self.ps.rho[i] = rho

    @ti.func
    def update_density(self, dt):
        """Fluid density and pressure (and each fluid a set to g and the kernel bodies'
        part, which :meth:`update_forces` adds the pairs to), then the walls' and the
        boundary particles' state and the fluid's force on the latter
        (:meth:`BoundaryState.boundary_state`).

        Summation: rho from the positions. Continuity: rho drifts like a position,
        rho += dt * drho(x_{n+1}, v_{n+1/2}), from the rates of all particles first,
        each fluid pair evaluated once for both ends (:meth:`Grid.sweep`).
        """
        ps = self.ps
        if ti.static(self.continuity):  # drho cleared by the drift (Integrator.kick_drift)
            self.grid.sweep(self._continuity_visit, True)
        else:
            self.grid.sweep(self._sum_visit, False)
        for i in range(ps.n_fluid):
            if ti.static(self.continuity):
                ps.rho[i] += ps.drho[i] * dt
            elif ti.static(self.solid_in_density):
                solid = self.bodies.kernel_density(i)
                self.solid[i] = solid
                ps.rho[i] += solid
            ps.p[i] = self.pressure(ps.rho[i])
            irho = 1.0 / ps.rho[i]
            ps.pr[i] = ps.p[i] * irho * irho
            ps.vw[i] = ps.v[i]  # the velocity pair forces see (walls: boundary_state)
            # the acceleration update_forces sums the pairs into, set here rather than
            # in a pass of its own (a launch of every worker, docs/performance.md)
            a = self.g_vec()
            if ti.static(self.has_kernel_bodies):
                a += self.bodies.kernel_accel(i)
            ps.a[i] = a
        self.boundary_state(dt)  # the walls' and boundary particles' (BoundaryState)

    # ------------------------------------------------------------ forces
    @ti.func
    def pair_accel(
        self,
        i,
        j,
        nb: ti.template(),
        rij,
        r,
        fluid_j: ti.template(),
        pressure: ti.template(),
    ):
        """Acceleration of fluid particle i due to particle j (any kind), m/s^2.

        Branch-free (kinds chosen with selects), so that the neighbour loop vectorises;
        zero for j = i and outside the support, where grad W vanishes. With ``fluid_j``
        (static) j's kind and mass are known and not gathered. With ``pressure``
        (static) only the pressure term: the rest is the viscous part.
        """
        ps = self.ps
        rho_i, p_i = ps.rho[i], ps.p[i]
        kj = FLUID
        if ti.static(not fluid_j):
            kj = ps.kind[j]
        rho_j, pterm = nb["rho"], ps.pr[i] + nb["pr"]
        if ti.static(not self.body_extrapolated):
            # P_b = P_i, rho_b = rho_i mirrored onto a boundary (Akinci 2012); by default
            # a boundary pushes, never pulls, and ``body_suction`` lets it pull so far
            body = kj == BODY
            rho_j = ti.select(body, rho_i, rho_j)
            pterm = ti.select(body, 2.0 * ti.max(p_i, -self.body_suction) / rho_i**2, pterm)
        # one division for 1/r, 1/(r^2 + eta^2), 1/(rho_i + rho_j) and 1/rho_j: a
        # division is cheaper than gathering a stored 1/rho_j
        rs, s2, rsum = ti.max(r, self.kernel.r_min), r * r + self.eta2, rho_i + rho_j
        inv_j = 1.0 / (rs * s2 * rsum * rho_j)
        inv = inv_j * rho_j
        gw = (self.kernel.dw(r) * inv * s2 * rsum) * rij
        inv_r2e = inv * rs * rsum
        mj = self.mass_of(j, fluid_j)
        res = -mj * pterm * gw
        if ti.static(not pressure):
            vij = ps.v[i] - nb["vw"]
            visc = mj
            if ti.static(not self.no_slip):  # free slip: no viscous terms with walls
                visc = ti.select(kj == WALL, 0.0, mj)
            if ti.static(self.alpha > 0.0):
                mu = self.h * ti.min(vij.dot(rij), 0.0) * inv_r2e
                pi_ij = -self.alpha * self.c0 * mu * 2.0 * (inv * rs * s2)  # / mean density
                res += -visc * pi_ij * gw
            if ti.static(self.nu > 0.0):
                coef = self.nu * rsum * (inv_j * rs * s2 * rsum) / rho_i  # nu rsum / (rho_i rho_j)
                res += visc * coef * rij.dot(gw) * inv_r2e * vij
        return res

    @ti.func
    def _force_task(
        self, i, j, nb: ti.template(), rij, r, acc: ti.template(), fluid_j: ti.template()
    ):
        a = self.pair_accel(i, j, nb, rij, r, fluid_j, False)
        acc += a
        return -a  # j's share (fluid j: m_i = m_j, the terms antisymmetric)

    @ti.func
    def _continuity_task(
        self, i, j, nb: ti.template(), rij, r, acc: ti.template(), fluid_j: ti.template()
    ):
        ps = self.ps
        kj = FLUID
        vj = nb["v"]
        if ti.static(not fluid_j):
            kj = ps.kind[j]
            vj = ti.select(kj == WALL, ti.Vector.zero(ti.f32, self.dim), vj)
        rs, s2, rho_j = ti.max(r, self.kernel.r_min), r * r + self.eta2, nb["rho"]
        inv = 1.0 / (rs * s2 * rho_j)  # one division for 1/r, 1/(r^2 + eta^2) and 1/rho_j
        gw = (self.kernel.dw(r) * inv * s2 * rho_j) * rij
        mj = self.mass_of(j, fluid_j)
        flux = mj * (ps.v[i] - vj).dot(gw)  # the same at j (fluid j: m_i = m_j)
        acc += flux
        share_j = flux
        if ti.static(self.delta > 0.0):
            # diffuse only the departure from hydrostatics (Fourtakas et al. 2019)
            drho = ps.rho[i] - rho_j - self.hydro * rij.dot(self.g_vec())
            psi = 2.0 * drho * rij.dot(gw) * (inv * rs * rho_j)
            share = self.delta * self.h * self.c0 * psi * mj * (inv * rs * s2)
            acc += ti.select(kj == FLUID, share, 0.0)
            share_j -= share * rho_j / ps.rho[i]  # psi_ji = -psi_ij, divided by rho_i
        return share_j

    @ti.func
    def body_reaction(self, b):
        """The fluid's force on body particle b into ``fb``, N: the pair forces of its
        fluid neighbours, with their pressures and b's state as the force sweep uses
        them (nothing of the sweep's own)."""
        f = ti.Vector.zero(ti.f32, self.dim)
        self.grid.for_each_neighbour(b, self._reaction_task, f, ())
        self.ps.fb[b] = f

    @ti.func
    def _reaction_of(self, b, i, rbi, r, fluid_i: ti.template(), pressure: ti.template()):
        # a boundary particle's list holds fluid only; its walk reads the kinds. Here
        # the pair's j is b itself
        own = {name: self.grid.source[name][b] for name in ti.static(FORCE_FIELDS)}
        f = ti.Vector.zero(ti.f32, self.dim)
        if ti.static(fluid_i):
            f = -self.m0 * self.pair_accel(i, b, own, -rbi, r, False, pressure)
        elif self.ps.kind[i] == FLUID:
            f = -self.ps.mass[i] * self.pair_accel(i, b, own, -rbi, r, False, pressure)
        return f

    @ti.func
    def _reaction_task(
        self, b, i, nb: ti.template(), rbi, r, acc: ti.template(), fluid_i: ti.template()
    ):
        acc += self._reaction_of(b, i, rbi, r, fluid_i, False)

    @ti.func
    def _pressure_reaction_task(
        self, b, i, nb: ti.template(), rbi, r, acc: ti.template(), fluid_i: ti.template()
    ):
        acc += self._reaction_of(b, i, rbi, r, fluid_i, True)

    @ti.func
    def _force_visit(self, i, part: ti.template()):
        a = ti.Vector.zero(ti.f32, self.dim)
        self.grid.for_each_pair_staged(
            i, self._force_task, a, FORCE_FIELDS, HEAVY_LANES, self.ps.a, self.dim, part
        )
        self.ps.a[i] = self.ps.a[i] + a

    @ti.func
    def update_forces(self):
        """Fluid accelerations, each fluid pair evaluated once for both ends
        (:meth:`Grid.sweep`), added to g and the kernel bodies' part that
        :meth:`update_density` set (which also took the fluid's force on each body
        particle, ``BoundaryState.body_reaction``)."""
        self.grid.sweep(self._force_visit, True)
        if ti.static(self.transport.enabled):
            self.transport.accelerate()

    @ti.func
    def pressure_reactions(self, out: ti.template()):
        """The pressure part of the fluid force on every body particle, N, into ``out``
        (sorted order, as ``fb``); the rest of ``fb`` is the viscous part. Valid after
        the forces, with the lists and the pressures they used."""
        ps = self.ps
        for b in range(ps.n_fluid, ps.n):
            if ps.kind[b] == BODY:
                f = ti.Vector.zero(ti.f32, self.dim)
                self.grid.for_each_neighbour(b, self._pressure_reaction_task, f, ())
                out[b] = f
