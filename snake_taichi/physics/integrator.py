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
from .domain import Domain
from .particles import Particles


@ti.data_oriented
class Integrator:
    """Kick and drift kernels for the fluid particles."""

    def __init__(self, scene: Scene, ps: Particles, domain: Domain, transport_a) -> None:
        """``transport_a``: the fluid's transport acceleration by pid (FluidModel), which
        the drift adds when the scene asks for the transport velocity."""
        self.ps, self.dim, self.domain = ps, scene.dim, domain
        self.transport, self.transport_a = scene.sph.transport_velocity, transport_a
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
    def kick(self, dt, damp, centre, step):
        """v = (v + a dt) * damp (a half kick when called with dt/2; damp = 1 normally),
        then the sponge's damping of the whole step ``step`` about the body at ``centre``."""
        ps = self.ps
        for i in range(ps.n_fluid):  # the fluid's range (Particles)
            f = damp
            if ti.static(self.sponge):
                f *= self.sponge_factor(ps.x[i][0], centre, step)
            ps.v[i] = (ps.v[i] + ps.a[i] * dt) * f

    @ti.func
    def kick_drift(self, dt):
        """Steps 1 and 2: half kick, drift, then the domain faces."""
        ps = self.ps
        for i in range(ps.n_fluid):
            v = ps.v[i] + ps.a[i] * (0.5 * dt)
            u = v  # the velocity the particle drifts with
            if ti.static(self.transport):  # Adami et al. 2013: u~ = u + dt/2 a_b
                u = v + self.transport_a[ps.pid[i]] * (0.5 * dt)
            x = ps.x[i] + u * dt
            x, v = self.domain.reflect(self.domain.wrap(x), v, 0.0)
            ps.x[i] = x
            ps.v[i] = v
