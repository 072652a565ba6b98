"""Velocity Verlet (paper, section 2.3) as its steps, and the domain's walls.

    1. half kick   v += a dt/2
    2. drift       x += v dt          then reflecting / periodic faces (with the
                                       transport velocity, x += (v + a_b dt/2) dt:
                                       Adami, Hu & Adams 2013, physics/transport.py)
    3. forces      a(x, v)            (done by the fluid and body models; with the
                                       continuity equation rho drifts like x first:
                                       rho += dt drho(x, v), see fluid.update_density)
    4. half kick   v += a dt/2

Reflecting faces follow the paper: a particle that leaves the field has its normal
velocity reversed and is mirrored back inside. Periodic faces wrap the position.

The sponge (``domain.sponge``) is an absorbing band of a channel periodic along x,
centred half a channel from the first body's centre of mass, so it moves with the
swimmer: there the last half kick relaxes the fluid's velocity towards rest,
v /= 1 + dt r(s), with r = (1 - |s| / (l/2))^2 / tau at the distance s from the
band's centre (a quadratic ramp, so the band's edge does not reflect the wake; the
absorbing layers of Israeli & Orszag 1981). It stands for the still water far away
from a swimmer in an unbounded channel.
"""

import taichi as ti

from ..config.schema import Scene
from .blocks import reduce_blocks
from .domain import Domain
from .particles import Particles


@ti.data_oriented
class Integrator:
    """Kick and drift kernels for the fluid particles."""

    def __init__(
        self, scene: Scene, ps: Particles, domain: Domain, transport_a, fused: bool
    ) -> None:
        """``transport_a``: the fluid's transport acceleration by pid (FluidModel), which
        the drift adds when the scene asks for the transport velocity; ``fused`` (the
        CPU's passes): the displacement and the health numbers in the kicks' passes."""
        self.ps, self.dim, self.domain = ps, scene.dim, domain
        self.transport, self.transport_a = scene.sph.transport_velocity, transport_a
        # the continuity density's rate, summed into by the next density pass, starts
        # from zero there: the drift clears it rather than a pass of its own
        self.clear_rate = scene.sph.density == "continuity"
        self.fused = fused
        self.blocks = reduce_blocks(ps.n_fluid)  # (count, size): the fluid's blocks (fused)
        dom = scene.domain
        self.sponge = dom.sponge.length > 0
        self.sponge_half, self.sponge_rate = 0.5 * dom.sponge.length, 1.0 / dom.sponge.time

    @ti.func
    def sponge_factor(self, x: ti.f32, centre: ti.f32, dt: ti.f32) -> ti.f32:
        """1 / (1 + dt r(s)): the sponge's damping of a step dt at x, the body's centre at
        ``centre`` (1 outside the band)."""
        s = self.domain.axis_image(x - centre - 0.5 * self.domain.length[0], 0)
        u = ti.max(1.0 - ti.abs(s) / self.sponge_half, 0.0)
        return 1.0 / (1.0 + dt * self.sponge_rate * u * u)

    @ti.func
    def _kick_one(self, i, dt, damp, centre, step):
        f = damp
        if ti.static(self.sponge):
            f *= self.sponge_factor(self.ps.x[i][0], centre, step)
        self.ps.v[i] = (self.ps.v[i] + self.ps.a[i] * dt) * f

    @ti.func
    def kick(self, dt, damp, centre, step, health: ti.template()):
        """v = (v + a dt) * damp (a half kick when called with dt/2; damp = 1 normally),
        then the sponge's damping of the whole step ``step`` about the body at
        ``centre``. Fused (CPU): the fluid's health numbers in the same pass
        (``Health.fluid``), in blocks of consecutive particles, one reduction each,
        as in :meth:`kick_drift`: a pass of its own over the fluid costs a launch of
        every worker, which on the project's machines costs about as much as a short
        pass itself (``docs/performance.md``)."""
        ps = self.ps
        if ti.static(self.fused):
            count, size = ti.static(self.blocks)
            for blk in range(count):
                acc = health.zero()
                for i in range(blk * size, ti.min((blk + 1) * size, ps.n_fluid)):
                    self._kick_one(i, dt, damp, centre, step)
                    acc = health.fluid(i, acc)
                health.add(acc)
        else:
            for i in range(ps.n_fluid):  # the fluid's range (Particles)
                self._kick_one(i, dt, damp, centre, step)

    @ti.func
    def _drift_one(self, i, dt):
        """Particle i's half kick, drift and faces; returns its new position."""
        ps = self.ps
        v = ps.v[i] + ps.a[i] * (0.5 * dt)
        u = v  # the velocity the particle drifts with
        if ti.static(self.transport):  # Adami et al. 2013: u~ = u + dt/2 a_b
            u = v + self.transport_a[ps.pid[i]] * (0.5 * dt)
        x = ps.x[i] + u * dt
        x, v = self.domain.reflect(self.domain.wrap(x), v, 0.0)
        ps.x[i] = x
        ps.v[i] = v
        if ti.static(self.clear_rate):
            ps.drho[i] = 0.0
        return x

    @ti.func
    def kick_drift(self, dt, grid: ti.template()):
        """Steps 1 and 2: half kick, drift, then the domain faces, and the density rate
        cleared (continuity). Fused (CPU): the fluid's largest displacement since the
        lists were built, into ``grid.moved`` (an atomic max a block, which the caller
        clears first; the placement of the body particles takes theirs)."""
        ps = self.ps
        if ti.static(self.fused):
            count, size = ti.static(self.blocks)
            for blk in range(count):
                d2 = 0.0
                for i in range(blk * size, ti.min((blk + 1) * size, ps.n_fluid)):
                    d2 = ti.max(d2, grid.moved2(i, self._drift_one(i, dt)))
                ti.atomic_max(grid.moved[None], ti.sqrt(d2))
        else:
            for i in range(ps.n_fluid):
                self._drift_one(i, dt)
