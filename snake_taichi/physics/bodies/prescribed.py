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

In 3D the shape lies in the gait plane of the start (axes t0 and its left N x t0), and
the frame is a quaternion turning at Omega = R I^-1 (R^T L - h), with I the shape's
inertia tensor and L, h vectors: translation and rotation are free in every direction.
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
        """The chain's body-frame shape at t into ``_shape_*``; returns (I, h): scalars
        in 2D, in 3D the inertia tensor and h as a vector, in the start's frame."""
        r, dr = self._ramp(k0, t), self._ramp_rate(k0, t)
        x, y, vx, vy = 0.0, 0.0, 0.0, 0.0
        msum = 0.0
        c, vc = ti.Vector.zero(ti.f32, self.dim), ti.Vector.zero(ti.f32, self.dim)
        e1, e2 = self._plane_axes(k0)
        for j in range(k0, self.last[k0] + 1):
            arg = self.gait_omega[j] * t + self.phase[j]
            yj = self.lateral[j] * ti.sin(arg) * r
            vyj = self.lateral[j] * (self.gait_omega[j] * ti.cos(arg) * r + ti.sin(arg) * dr)
            if j > k0:
                dy, dvy = yj - y, vyj - vy
                root = ti.sqrt(ti.max(self.rest[j - 1] ** 2 - dy * dy, 1e-12))
                x, vx = x - root, vx + dy * dvy / root
            y, vy = yj, vyj
            if ti.static(self.dim == 2):
                self._shape_d[j] = ti.Vector([x, y])
                self._shape_v[j] = ti.Vector([vx, vy])
            else:  # in the gait plane: e1 the starting direction, e2 its left
                self._shape_d[j] = x * e1 + y * e2
                self._shape_v[j] = vx * e1 + vy * e2
            msum += self.M[j]
            c += self.M[j] * self._shape_d[j]
            vc += self.M[j] * self._shape_v[j]
        c, vc = c / msum, vc / msum
        for j in range(k0, self.last[k0] + 1):
            d = self._shape_d[j] - c
            v = self._shape_v[j] - vc
            self._shape_d[j], self._shape_v[j] = d, v
        return self._shape_inertia(k0, e1, e2)

    @ti.func
    def _plane_axes(self, k0):
        """The body frame's in-plane axes at the start: (1, 0), (0, 1) in 2D; in 3D the
        starting direction l0 x N and its left l0 = N x t0 (``fixed_normal``)."""
        if ti.static(self.dim == 2):
            return ti.Vector([1.0, 0.0]), ti.Vector([0.0, 1.0])
        else:
            l0 = self.fixed_normal[k0]
            return l0.cross(self.plane_normal[k0]), l0

    @ti.func
    def _zero_inertia(self):
        """A zero moment of inertia: 0.0 in 2D, the zero tensor in 3D."""
        if ti.static(self.dim == 2):
            return 0.0
        else:
            return ti.Matrix.zero(ti.f32, 3, 3)

    @ti.func
    def _shape_inertia(self, k0, e1, e2):
        """Each disc's tangent angle a_i and its rate (``_shape_a``, ``_shape_w``), and
        the shape's (I, h) about its centre."""
        inertia, h = self._zero_inertia(), self.spin_zero()
        for j in range(k0, self.last[k0] + 1):
            a = ti.select(self.prev[j] >= 0, self.prev[j], j)
            b = ti.select(self.next[j] >= 0, self.next[j], j)
            tan = self._shape_d[a] - self._shape_d[b]  # towards the head
            dtan = self._shape_v[a] - self._shape_v[b]
            d, v = self._shape_d[j], self._shape_v[j]
            if ti.static(self.dim == 2):
                self._shape_a[j] = ti.atan2(tan[1], tan[0])
                self._shape_w[j] = (tan[0] * dtan[1] - tan[1] * dtan[0]) / tan.norm_sqr()
                inertia += self.M[j] * d.norm_sqr() + self.I[j]
                h += self.M[j] * (d[0] * v[1] - d[1] * v[0]) + self.I[j] * self._shape_w[j]
            else:  # about the plane's normal N; I the tensor sum M (|d|^2 1 - d d^T) + I_i 1
                n = self.plane_normal[k0]
                self._shape_a[j] = ti.atan2(tan.dot(e2), tan.dot(e1))
                self._shape_w[j] = tan.cross(dtan).dot(n) / tan.norm_sqr()
                eye = ti.Matrix.identity(ti.f32, 3)
                inertia += self.M[j] * (d.norm_sqr() * eye - d.outer_product(d)) + self.I[j] * eye
                h += self.M[j] * d.cross(v) + self.I[j] * self._shape_w[j] * n
        return inertia, h

    @ti.func
    def _start_prescribed(self):
        """Each prescribed chain at rest in the frame of its straight start: the centre
        of mass of the metaballs, the frame along the tail-to-head direction (3D: the
        identity, the shape being built on the starting axes)."""
        ti.loop_config(serialize=self.serial)
        for k in range(self.n):
            if self.prescribed[k] == 1 and k == self.first[k]:
                c, m = ti.Vector.zero(ti.f32, self.dim), 0.0
                for j in range(k, self.last[k] + 1):
                    c += self.M[j] * self.X[j]
                    m += self.M[j]
                axis = self.X[k] - self.X[self.last[k]]
                self.pk_com[k] = c / m
                self.pk_vcom[k] = ti.Vector.zero(ti.f32, self.dim)
                if ti.static(self.dim == 2):
                    self.pk_theta[k] = ti.atan2(axis[1], axis[0])
                    self.pk_theta0[k] = self.pk_theta[k]
                else:
                    self.pk_theta[k] = ti.Vector([1.0, 0.0, 0.0, 0.0])
                self.pk_L[k] = self.spin_zero()

    @ti.func
    def _prescribed_kick(self, k0, dt):
        """V_c += F / M dt and L += tau dt, with F and tau the chain's total force and
        torque about its centre (springs and bending are internal and cancel)."""
        f, tau, m = ti.Vector.zero(ti.f32, self.dim), self.spin_zero(), 0.0
        c = self.pk_com[k0]
        for j in range(k0, self.last[k0] + 1):
            r = self.X[j] - c
            f += self.F[j]
            tau += self.moment(r, self.F[j]) + self.tau[j]
            m += self.M[j]
        self.pk_vcom[k0] += f / m * dt
        self.pk_L[k0] += tau * dt

    @ti.func
    def _frame_spin(self, k0, inertia, h):
        """The frame's angular velocity (L - h) / I; in 3D with I and h turned from the
        start's frame into the world's, Omega = R I^-1 (R^T L - h)."""
        if ti.static(self.dim == 2):
            return (self.pk_L[k0] - h) / inertia
        else:
            q = self.pk_theta[k0]
            local = self.rot(self.conj(q), self.pk_L[k0]) - h
            return self.rot(q, inertia.inverse() @ local)

    @ti.func
    def _prescribed_drift(self, k0, dt, t):
        """Drift the centre and the frame from t - dt to t (the frame at the midpoint's
        rate), then place the metaballs on the shape at t."""
        self.pk_com[k0] += self.pk_vcom[k0] * dt
        inertia, h = self._shape(k0, t - 0.5 * dt)
        self.pk_theta[k0] = self.turn(self.pk_theta[k0], self._frame_spin(k0, inertia, h), dt)
        inertia, h = self._shape(k0, t)
        spin = self._frame_spin(k0, inertia, h)
        theta, c, vc = self.pk_theta[k0], self.pk_com[k0], self.pk_vcom[k0]
        for j in range(k0, self.last[k0] + 1):
            r = self.rot(theta, self._shape_d[j])
            self.X[j] = c + r
            self.V[j] = vc + self.spin_cross(spin, r) + self.rot(theta, self._shape_v[j])
            if ti.static(self.dim == 2):
                self.phi[j] = theta - self.pk_theta0[k0] + self._shape_a[j]  # 0 at the start
                self.omega[j] = spin + self._shape_w[j]
            else:  # the frame, then the tangent's turn about N (0 at the start)
                a, n = 0.5 * self._shape_a[j], self.plane_normal[k0]
                s = ti.sin(a)
                turn = ti.Vector([ti.cos(a), s * n[0], s * n[1], s * n[2]])
                self.phi[j] = self.qmul(theta, turn)
                self.omega[j] = spin + self.rot(theta, self._shape_w[j] * n)
