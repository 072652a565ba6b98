"""Prescribed midlines (gait mode "prescribed"): the shape is given, the rigid motion free.

Metaball i of a chain sits at X_c + R(theta) d_i(t), where d_i is the prescribed shape
in the body frame, less its centre of mass: lateral y_i = A_i sin(omega t + theta_i)
(ramped), and x_i placed so that every link keeps its rest length,
x_i = x_i-1 - sqrt(L0^2 - (y_i - y_i-1)^2). The deformation thus carries no linear
momentum; the centre X_c and the angular momentum L about it are integrated from the
external forces and torques (velocity Verlet, like the discs), and the frame turns at

    Omega = (L - h) / I,  I = sum M |d|^2 + sum I_disc,  h = sum M d x d' + sum I_disc a',

so that the deformation's own angular momentum h is not the body's: in vacuum L stays
0 and the frame recoils by exactly -h / I (Carling, Williams & Bowtell 1998; Gazzola,
Chatelain, van Rees & Koumoutsakos 2011, J. Comput. Phys. 230, 7093, section 2.3).
Each disc turns with the local tangent a_i of the midline, so the rim moves with
the body rather than spinning freely (their angle phi is 0 at the straight start).
"""

import math

import taichi as ti


class Prescribed:
    """Mixin of :class:`~snake_taichi.physics.bodies.chains.Bodies`: prescribed midlines."""

    @ti.func
    def _ramp_rate(self, k, t: ti.f32) -> ti.f32:
        """d/dt of :meth:`_ramp`: (pi / 2T) sin(pi t / T) for t < T, else 0."""
        rate = 0.0
        if self.ramp[k] > 0.0 and t < self.ramp[k]:
            rate = 0.5 * math.pi / self.ramp[k] * ti.sin(math.pi * t / self.ramp[k])
        return rate

    @ti.func
    def _shape(self, k0, t: ti.f32):
        """The chain's body-frame shape at t into ``_shape_*``; returns (I, h)."""
        r, dr = self._ramp(k0, t), self._ramp_rate(k0, t)
        x, y, vx, vy = 0.0, 0.0, 0.0, 0.0
        msum = 0.0
        c, vc = ti.Vector.zero(ti.f32, 2), ti.Vector.zero(ti.f32, 2)
        for j in range(k0, self.last[k0] + 1):
            arg = self.gait_omega[j] * t + self.phase[j]
            yj = self.lateral[j] * ti.sin(arg) * r
            vyj = self.lateral[j] * (self.gait_omega[j] * ti.cos(arg) * r + ti.sin(arg) * dr)
            if j > k0:
                dy, dvy = yj - y, vyj - vy
                root = ti.sqrt(ti.max(self.rest[j - 1] ** 2 - dy * dy, 1e-12))
                x, vx = x - root, vx + dy * dvy / root
            y, vy = yj, vyj
            self._shape_d[j] = ti.Vector([x, y])
            self._shape_v[j] = ti.Vector([vx, vy])
            msum += self.M[j]
            c += self.M[j] * self._shape_d[j]
            vc += self.M[j] * self._shape_v[j]
        c, vc = c / msum, vc / msum
        inertia, h = 0.0, 0.0
        for j in range(k0, self.last[k0] + 1):
            d = self._shape_d[j] - c
            v = self._shape_v[j] - vc
            self._shape_d[j], self._shape_v[j] = d, v
        for j in range(k0, self.last[k0] + 1):
            a = ti.select(self.prev[j] >= 0, self.prev[j], j)
            b = ti.select(self.next[j] >= 0, self.next[j], j)
            tan = self._shape_d[a] - self._shape_d[b]  # towards the head
            dtan = self._shape_v[a] - self._shape_v[b]
            self._shape_a[j] = ti.atan2(tan[1], tan[0])
            self._shape_w[j] = (tan[0] * dtan[1] - tan[1] * dtan[0]) / tan.norm_sqr()
            d, v = self._shape_d[j], self._shape_v[j]
            inertia += self.M[j] * d.norm_sqr() + self.I[j]
            h += self.M[j] * (d[0] * v[1] - d[1] * v[0]) + self.I[j] * self._shape_w[j]
        return inertia, h

    @ti.func
    def _start_prescribed(self):
        """Each prescribed chain at rest in the frame of its straight start: the centre
        of mass of the metaballs, the frame along the tail-to-head direction."""
        for k in range(self.n):
            if self.prescribed[k] == 1 and k == self.first[k]:
                c, m = ti.Vector.zero(ti.f32, 2), 0.0
                for j in range(k, self.last[k] + 1):
                    c += self.M[j] * self.X[j]
                    m += self.M[j]
                axis = self.X[k] - self.X[self.last[k]]
                self.pk_com[k] = c / m
                self.pk_vcom[k] = ti.Vector.zero(ti.f32, 2)
                self.pk_theta[k] = ti.atan2(axis[1], axis[0])
                self.pk_theta0[k] = self.pk_theta[k]
                self.pk_L[k] = 0.0

    @ti.func
    def _prescribed_kick(self, k0, dt):
        """V_c += F / M dt and L += tau dt, with F and tau the chain's total force and
        torque about its centre (springs and bending are internal and cancel)."""
        f, tau, m = ti.Vector.zero(ti.f32, 2), 0.0, 0.0
        c = self.pk_com[k0]
        for j in range(k0, self.last[k0] + 1):
            r = self.X[j] - c
            f += self.F[j]
            tau += r[0] * self.F[j][1] - r[1] * self.F[j][0] + self.tau[j]
            m += self.M[j]
        self.pk_vcom[k0] += f / m * dt
        self.pk_L[k0] += tau * dt

    @ti.func
    def _prescribed_drift(self, k0, dt, t):
        """Drift the centre and the frame from t - dt to t (the frame at the midpoint's
        rate), then place the metaballs on the shape at t."""
        self.pk_com[k0] += self.pk_vcom[k0] * dt
        inertia, h = self._shape(k0, t - 0.5 * dt)
        self.pk_theta[k0] += (self.pk_L[k0] - h) / inertia * dt
        inertia, h = self._shape(k0, t)
        spin = (self.pk_L[k0] - h) / inertia
        theta, c, vc = self.pk_theta[k0], self.pk_com[k0], self.pk_vcom[k0]
        for j in range(k0, self.last[k0] + 1):
            r = self.rot(theta, self._shape_d[j])
            self.X[j] = c + r
            self.V[j] = vc + spin * ti.Vector([-r[1], r[0]]) + self.rot(theta, self._shape_v[j])
            self.phi[j] = theta - self.pk_theta0[k0] + self._shape_a[j]  # 0 at the start
            self.omega[j] = spin + self._shape_w[j]
