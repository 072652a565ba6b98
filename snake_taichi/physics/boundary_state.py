"""What the walls' and the metaballs' boundary particles show the fluid.

A mixin of :class:`~snake_taichi.physics.fluid.FluidModel`: after the fluid's pressure,
one pass over the other particles gives each wall particle its pressure and velocity
extrapolated from the fluid around it (Adami, Hu & Adams 2012, eqs. 22-27), and each
boundary particle its velocity (no-slip: Adami's extrapolation with the rim moving)
and, when the scene asks, its extrapolated pressure (Adami's eq. 27 with the rim's
acceleration), then the fluid's force on it. One pass for all of it: a pass of its
own costs a launch of every worker (docs/performance.md).
"""

import taichi as ti

from .particles import BODY, FLUID, WALL

WALL_FIELDS = ("p", "rho", "v")  # the fluid's fields a wall's sums read


class BoundaryState:
    """Mixin of :class:`~snake_taichi.physics.fluid.FluidModel`: the non-fluid state."""

    @ti.func
    def boundary_state(self, dt):
        """The walls' and the boundary particles' state from the fluid's, one pass over
        the non-fluid range (a kind the scene lacks is left out). The same pass takes
        the fluid's force on each boundary particle: it needs the fluid's pressure and
        the particle's own state, both final here, and nothing of the force sweep."""
        ps = self.ps
        if ti.static(ps.n_body or ps.n_wall):
            for i in range(ps.n_fluid, ps.n):
                if ti.static(ps.n_wall):
                    if ps.kind[i] == WALL:
                        self._wall_state(i)
                if ti.static(ps.n_body):
                    if ps.kind[i] == BODY:
                        self._body_state(i, dt)
                        self.body_reaction(i)  # FluidModel: the fluid's force on it

    @ti.func
    def _wall_state(self, i):
        """Wall particle i's extrapolated pressure and velocity (Adami et al. 2012)."""
        acc = ti.Vector.zero(ti.f32, 2 + self.dim)
        self.grid.for_each_neighbour(i, self._wall_task, acc, WALL_FIELDS)
        p, vw = 0.0, ti.Vector.zero(ti.f32, self.dim)
        if acc[1] > 0.0:
            p = acc[0] / acc[1]
            for a in ti.static(range(self.dim)):
                vw[a] = -acc[2 + a] / acc[1]  # 2 v_wall - v_fluid, v_wall = 0
        self._store_pressure(i, p)
        self.ps.vw[i] = vw

    @ti.func
    def density_of(self, p: ti.f32) -> ti.f32:
        """Inverse Tait equation (wall particles, Adami 2012 eq. 28)."""
        return self.rho0 * ti.max((p - self.pb) / self.p0 + 1.0, 1e-3) ** self.inv_gamma

    @ti.func
    def _wall_task(
        self, i, j, nb: ti.template(), rij, r, acc: ti.template(), fluid_j: ti.template()
    ):
        ps = self.ps
        w = self.kernel.w(r)
        if ti.static(not fluid_j):
            w = ti.select(ps.kind[j] == FLUID, w, 0.0)
        if ti.static("p" in nb):  # gathered unless only the velocity is wanted
            acc[0] += nb["p"] * w + nb["rho"] * self.g_vec().dot(rij) * w
            if ti.static(acc.n > 2 + self.dim):  # a boundary particle's: sum rho_f r_bf W
                for a in ti.static(range(self.dim)):
                    acc[2 + self.dim + a] += nb["rho"] * rij[a] * w
        acc[1] += w
        for a in ti.static(range(self.dim)):
            acc[2 + a] += nb["v"][a] * w

    @ti.func
    def _store_pressure(self, i, p_extrapolated):
        """A wall's or boundary particle's extrapolated pressure (clamped if the scene
        asks), its density by the inverse Tait equation, and p / rho^2."""
        ps = self.ps
        p = p_extrapolated
        if ti.static(self.clamp):
            p = ti.max(p, 0.0)
        ps.p[i] = p
        ps.rho[i] = self.density_of(p)
        irho = 1.0 / ps.rho[i]
        ps.pr[i] = p * irho * irho

    @ti.func
    def _body_state(self, i, dt):
        """What a metaball's boundary particle i shows the fluid: its own velocity, or
        from the Shepard sums of the fluid around it. No-slip at its rim
        (``body_velocity``): the viscous terms see vw_b = 2 v_b - v~, v~ the fluid's mean
        velocity around b (Adami, Hu & Adams 2012, eqs. 22-23, with the wall moving at
        v_b), so the fluid's velocity
        runs linearly through v_b at the rim rather than stepping to it. Extrapolated
        pressure (``body_pressure``): P_b = (sum_f P_f W + (g - a_b) . sum_f rho_f r_bf W)
        / sum_f W, the walls' eq. 27 with the rim's acceleration a_b, the change of v_b
        over the step (none at dt = 0; docs/physics.md, "Coupling to the fluid"), and
        rho_b from the inverse equation of state."""
        ps = self.ps
        ps.vw[i] = ps.v[i]
        if ti.static(self.body_no_slip or self.body_extrapolated):
            # the extrapolated pressure also sums rho_f r_bf W, for the rim's acceleration
            acc = ti.Vector.zero(
                ti.f32, ti.static(2 + (2 if self.body_extrapolated else 1) * self.dim)
            )
            # the mirrored pressure needs only the fluid's velocity here
            fields = ti.static(WALL_FIELDS if self.body_extrapolated else ("v",))
            self.grid.for_each_neighbour(i, self._wall_task, acc, fields)
            if ti.static(self.body_no_slip):
                vw = ps.v[i]
                if acc[1] > 0.0:
                    for a in ti.static(range(self.dim)):
                        vw[a] = 2.0 * ps.v[i][a] - acc[2 + a] / acc[1]
                ps.vw[i] = vw
            if ti.static(self.body_extrapolated):
                pid = ps.pid[i]
                a_b = ti.Vector.zero(ti.f32, self.dim)
                if dt > 0.0:
                    a_b = (ps.v[i] - self.rim_v[pid]) / dt
                self.rim_v[pid] = ps.v[i]
                p = self.pb  # no fluid around b: the rest state
                if acc[1] > 0.0:
                    r_w = ti.Vector([acc[2 + self.dim + a] for a in ti.static(range(self.dim))])
                    p = (acc[0] - a_b.dot(r_w)) / acc[1]
                self._store_pressure(i, p)
