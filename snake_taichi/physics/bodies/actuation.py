"""Actuation: the paper's harmonic force gait, the curvature gait and the heading hold.

Force mode: F = -A M omega^2 sin(omega t + theta_i) n (paper, section 3.2), with
theta_i = -i * phase_lag so the wave runs from the head (i = 0) to the tail, less its
net force and moment when it is internal (``_chain_net``). Curvature mode: the
bending springs are the muscles; joint i's rest angle is kappa_i ds sin(omega t +
theta_i), plus the heading hold's turning curvature (``_rest_angle``), so the gait is
internal by construction.
"""

import math

import numpy as np
import taichi as ti

from ...setup.metaballs import GAIT_COLUMNS


class Actuation:
    """Mixin of :class:`~snake_taichi.physics.bodies.chains.Bodies`: the gaits."""

    @ti.func
    def _normal(self, k):
        n = self.fixed_normal[k]
        if self.follow[k] == 1:
            a = self.prev[k] if self.prev[k] >= 0 else k
            c = self.next[k] if self.next[k] >= 0 else k
            t = self.X[a] - self.X[c]
            t /= ti.max(t.norm(), 1e-12)
            if ti.static(self.dim == 2):
                n = ti.Vector([-t[1], t[0]])
            else:  # in the gait plane: N x t
                n = self.plane_normal[k].cross(t)
                n /= ti.max(n.norm(), 1e-12)
        return n

    @ti.func
    def _ramp(self, k, t: ti.f32) -> ti.f32:
        """Smooth start of the gait, (1 - cos(pi t / T)) / 2 for t < T; 1 without a ramp.

        Written as sin^2(pi t / 2T), the same number: in f32, 1 - cos(x) loses every
        digit near t = 0 (the first steps' ramp was 10% off at x ~ 1e-3)."""
        ramp = 1.0
        if self.ramp[k] > 0.0 and t < self.ramp[k]:
            ramp = ti.sin(0.5 * math.pi * t / self.ramp[k]) ** 2
        return ramp

    @ti.func
    def _gait(self, k, t: ti.f32):
        """The paper's harmonic force on metaball k at time t (zero in curvature mode)."""
        s = ti.sin(self.gait_omega[k] * t + self.phase[k]) * self._ramp(k, t)
        return (
            -self.amplitude[k]
            * self.M[k]
            * self.gait_omega[k]
            * self.gait_omega[k]
            * s
            * self._normal(k)
        )

    @ti.func
    def _rest_angle(self, j, t: ti.f32) -> ti.f32:
        """Curvature gait: the rest turning angle of joint j at time t, rad.

        theta*_j = ds (kappa_j sin(omega t + theta_j) ramp + kappa_h): the midline
        curvature wave of Gazzola et al. (2011) at the joints, running from head to
        tail like the force gait's, plus the heading hold's
        turning curvature kappa_h = clamp(g e, -1/L, 1/L): at most a turning circle of
        one body length's radius, a fraction of the gait's own curvature. The error
        e = s (psi - psi_t) + atan(d / L) of the heading psi, its mean over a gait
        period (s = -1 for a swimmer going tail first, +1 head first), steers onto the
        line through the starting centre of mass at the heading psi_t (line-of-sight
        guidance, lookahead L; d the centre's offset to the line's left), so a
        swimmer that crabs is brought back onto its course. A positive kappa_h bends
        the body counter-clockwise from head to tail, so the head, swimming along
        that arc, turns clockwise.
        """
        kap = self.kappa[j] * ti.sin(self.gait_omega[j] * t + self.phase[j]) * self._ramp(j, t)
        if self.heading_gain[j] > 0.0:
            h0 = self.first[j]
            h = self.heading_mean[h0]
            d = self.course_offset[h0] * self.turn_cap[j]  # offset in body lengths
            turn = 0.0
            if ti.static(self.dim == 2):
                turn = ti.atan2(h[1], h[0]) - self.heading_target[j]
            else:  # the heading's angle in the gait plane from the course
                course, left = self.course_axes(h0)
                turn = ti.atan2(h.dot(left), h.dot(course))
            turn -= 2.0 * math.pi * ti.round(turn / (2.0 * math.pi))
            e = self._swim_sign(j) * turn + ti.atan2(d, 1.0)
            hold = ti.math.clamp(self.heading_gain[j] * e, -self.turn_cap[j], self.turn_cap[j])
            self.hold_kappa[j] = hold  # read out, to tell a saturated hold
            kap += hold
        return kap * self.rest[j]

    @ti.func
    def _swim_sign(self, j) -> ti.f32:
        """The heading hold's swimming direction s of joint j's chain. A body that swims
        tail first along its bent midline turns the other way: the heading terms change
        sign with it, from +1 at U >= 0 to -1 below -2 U_s (U_s = 0.01 L f, a tenth of
        the standing-wave bound of the mirror controls); the offset terms keep theirs,
        since the lookahead then lies behind the head."""
        u_s = 0.01 * self.gait_omega[j] / (2.0 * math.pi * self.turn_cap[j])
        return ti.math.clamp(1.0 + self.course_speed[self.first[j]] / u_s, -1.0, 1.0)

    @ti.func
    def _pitch_angle(self, j) -> ti.f32:
        """3D heading hold: joint j's rest pitch angle, rad: ds kappa_p with
        kappa_p = clamp(g e_p, -1/L, 1/L), e_p = s chi + atan(z / L), chi the period-
        mean heading's angle out of the gait plane (towards N) and z the centre's rise
        above the plane through the start; as the yaw term, s the swimming direction's
        sign. A positive angle bends the body about N x tau (tau the tailward tangent),
        which turns the head, swimming along the bend, back down towards the plane."""
        kap = 0.0
        if self.heading_gain[j] > 0.0:
            h0 = self.first[j]
            h = self.heading_mean[h0]
            chi = ti.asin(ti.math.clamp(h.dot(self.plane_normal[j]) / h.norm(), -1.0, 1.0))
            e = self._swim_sign(j) * chi + ti.atan2(self.course_rise[h0] * self.turn_cap[j], 1.0)
            kap = ti.math.clamp(self.heading_gain[j] * e, -self.turn_cap[j], self.turn_cap[j])
        return kap * self.rest[j]

    @ti.func
    def _chain_net(self, k0):
        """The net gait force and moment of the chain that starts at metaball k0.

        Stores the uniform acceleration a = sum F / sum M, the centre of mass c and
        the rigid angular acceleration alpha = tau / I about c (tau the moment of the
        forces less M a, I = sum M |X - c|^2) at k0. Internal actuation subtracts
        M_i (a + alpha x r_i) from every metaball, so that the gait, like muscles,
        exerts no net force and no net torque on the chain.
        """
        fsum, msum = ti.Vector.zero(ti.f32, self.dim), 0.0
        c = ti.Vector.zero(ti.f32, self.dim)
        for j in range(k0, self.last[k0] + 1):
            fsum += self.Fa[j]
            msum += self.M[j]
            c += self.M[j] * self.X[j]
        c /= msum
        acc = fsum / msum
        tau, inertia = self.spin_zero(), 0.0
        for j in range(k0, self.last[k0] + 1):
            r = self.X[j] - c
            tau += self.moment(r, self.Fa[j] - self.M[j] * acc)
            inertia += self.M[j] * r.norm_sqr()
        alpha = self.spin_zero()
        if ti.static(self.dim == 2):
            if inertia > 0.0:
                alpha = tau / inertia
        else:
            alpha = self._rigid_alpha(k0, c, tau, inertia)
        self._net_acc[k0] = acc
        self._net_com[k0] = c
        self._net_alpha[k0] = alpha

    @ti.func
    def _rigid_alpha(self, k0, c, tau, trace):
        """3D: alpha = I^-1 tau with I = sum M_j (|r_j|^2 1 - r_j r_j^T) about c. A
        straight chain's I is singular about its axis, where tau has no component:
        1e-6 of the trace (sum M |r|^2) on the diagonal keeps it invertible."""
        inertia = (1e-6 * trace) * ti.Matrix.identity(ti.f32, 3)
        for j in range(k0, self.last[k0] + 1):
            r = self.X[j] - c
            inertia += self.M[j] * (
                r.norm_sqr() * ti.Matrix.identity(ti.f32, 3) - r.outer_product(r)
            )
        alpha = ti.Vector.zero(ti.f32, 3)
        if trace > 0.0:
            alpha = inertia.inverse() @ tau
        return alpha

    @ti.func
    def _actuate(self, t):
        """Fa (force mode) and the joints' rest angles (curvature mode) at time t."""
        ti.loop_config(serialize=self.serial)
        for k in range(self.n):
            self.Fa[k] = self._gait(k, t)
            if self.curving[k] == 1:
                self.bend0[k] = self._rest_angle(k, t)
                if ti.static(self.dim == 3):
                    self.pitch0[k] = self._pitch_angle(k)
        ti.loop_config(serialize=self.serial)
        for k in range(self.n):
            if self.internal[k] == 1 and k == self.first[k]:
                self._chain_net(k)
        ti.loop_config(serialize=self.serial)
        for k in range(self.n):
            if self.internal[k] == 1:
                h = self.first[k]
                r = self.X[k] - self._net_com[h]
                rigid = self._net_acc[h] + self.spin_cross(self._net_alpha[h], r)
                self.Fa[k] -= self.M[k] * rigid

    def set_gait_columns(self, cols: dict[str, list]) -> None:
        """Load the gait's columns of :func:`~snake_taichi.setup.metaballs.metaball_columns`
        (:data:`~snake_taichi.setup.metaballs.GAIT_COLUMNS`): the running gait changes,
        the bodies' state does not."""
        for name in GAIT_COLUMNS:
            field = getattr(self, name)
            dtype = np.float32 if field.dtype == ti.f32 else np.int32
            field.from_numpy(np.asarray(cols[name], dtype=dtype))
