"""Fluid-body coupling: boundary particles carried by the discs and the skin, the
forces they pass back, and the paper's kernel-mode metaballs.

Boundary mode (Akinci et al. 2012): each disc carries its boundary particles rigidly,
each skin particle rides on its link (``place_particles``), and a metaball sums the
fluid forces on its particles, their torque, and its share of its links' skin
(``_skin_share``). Kernel mode: a metaball is the smoothed indicator of its disc and
acts on the fluid through the rim kernel Phi (``_kernel_pair``).
"""

import taichi as ti

from ...setup.kinds import BODY, FLUID
from ..blocks import reduce_blocks

KERNEL_BLOCKS = 64  # fluid blocks of the deterministic kernel-mode force reduction
SURFACE_SAMPLES = 257  # table of the rim kernel Phi over [-2h, 2h]


class Coupling:
    """Mixin of :class:`~snake_taichi.physics.bodies.chains.Bodies`: the coupling."""

    @ti.func
    def place_particles(self, grid: ti.template(), measure: ti.template()):
        """Move each disc's boundary particles rigidly with it, and each skin particle
        with its link: x = X_k + sigma (X_k+1 - X_k) + q n, so it stays at the same
        fraction of the link and distance from its axis as the link stretches and turns.
        With ``measure`` (static: the CPU's fused drift), their largest displacement
        since the lists were built into ``grid.moved``, a block's maximum at a time
        (``Integrator.kick_drift`` takes the fluid's; walls do not move).
        """
        ps = self.ps
        if ti.static(not measure):
            for i in range(ps.n_fluid, ps.n):  # after the fluid (Particles)
                if ps.kind[i] == BODY:
                    self._place(i)
        else:
            lo = ti.static(ps.n_fluid)
            count, size = ti.static(reduce_blocks(ps.n - lo))
            for blk in range(count):
                d2 = 0.0
                for i in range(lo + blk * size, ti.min(lo + (blk + 1) * size, ps.n)):
                    if ps.kind[i] == BODY:
                        d2 = ti.max(d2, grid.moved2(i, self._place(i)))
                ti.atomic_max(grid.moved[None], ti.sqrt(d2))

    @ti.func
    def _place(self, i):
        """Boundary particle i's position and velocity from its disc's or its link's
        motion; returns the position."""
        ps = self.ps
        pid = ps.pid[i]
        k = ps.owner[pid]
        x, v = ti.Vector.zero(ti.f32, self.dim), ti.Vector.zero(ti.f32, self.dim)
        if k >= 0:
            d = self.rot(self.phi[k], ps.offset[pid])
            x = self.X[k] + d
            v = self.V[k] + self.spin_cross(self.omega[k], d)
        elif ti.static(self.has_skin):  # skin particles exist only then
            k = ps.link[pid]
            sq = ps.offset[pid]
            if ti.static(self.dim == 2):
                d, n, wl, dv = self._link(k)
                x = self.X[k] + sq[0] * d + sq[1] * n
                v = self.V[k] + sq[0] * dv + sq[1] * wl * ti.Vector([-n[1], n[0]])
            else:  # x = X_k + sigma d + q1 n1 + q2 n2, and its rate
                d, dv, _, n1, n2, n1_dot, n2_dot = self._link_3d(k)
                x = self.X[k] + sq[0] * d + sq[1] * n1 + sq[2] * n2
                v = self.V[k] + sq[0] * dv + sq[1] * n1_dot + sq[2] * n2_dot
        x = self.domain.wrap(x)
        ps.x[i] = x
        ps.v[i] = v
        return x

    @ti.func
    def _metaball_of(self, pid):
        """The metaball a boundary particle rides on: its disc's, or its link's first."""
        k = self.ps.owner[pid]
        if k < 0:
            k = self.ps.link[pid]
        return k

    @ti.func
    def refresh_volumes(self, grid: ti.template()):
        """A skinned chain's boundary volumes from where its particles are now: V_b = 1 /
        sum_b' W(x_b - x_b') over the chain's boundary particles (Akinci et al. 2012,
        eq. 4, as at rest in ``setup/layout.py``), mass rho0 V_b. A link's skin strains
        as the link stretches and bends (q n stays, sigma d does not), and frozen rest
        volumes would weigh a stretched skin's thinned particles as if still packed.
        Called every step once the particles are placed, and after each rebuild: between
        rebuilds the cells still find every partner within the support (``Grid.walk``);
        a rebuild's new cells are right for a body moved by hand too."""
        ps = self.ps
        for b in range(ps.n_fluid, ps.n):
            if ps.kind[b] == BODY:
                k = self._metaball_of(ps.pid[b])
                if self.skinned[k] == 1:
                    chain, xb = self.first[k], ps.x[b]
                    ci = grid.cell_of(xb)
                    total = 0.0
                    for s in range(grid.n_rows):
                        for part in range(grid.n_parts(ci)):
                            j0, j1, _ = grid.row_range(ci, s, part, 1)
                            for j in range(j0, j1):
                                r = grid.box.nearest_image(xb - ps.x[j]).norm()
                                ok = ps.kind[j] == BODY  # the kernel is zero past the support
                                if ti.static(not self.one_chain):  # gathers: the chain of j
                                    if ok and r < self.support:
                                        ok = self.first[self._metaball_of(ps.pid[j])] == chain
                                total += ti.select(ok, self.kernel.w(r), 0.0)
                    ps.mass[b] = self.rho0 / total  # total >= W(0) > 0: b itself

    # ------------------------------------------------------------ kernel coupling
    @ti.func
    def _surface(self, d):
        """(Phi, dPhi/ds) of the rim kernel at signed distance d from the rim."""
        u = ti.math.clamp((d + self.support) / self.tab_ds, 0.0, SURFACE_SAMPLES - 1.001)
        j = ti.cast(ti.floor(u), ti.i32)
        f = u - j
        phi = (1 - f) * self.phi_tab[j] + f * self.phi_tab[j + 1]
        dphi = (1 - f) * self.dphi_tab[j] + f * self.dphi_tab[j + 1]
        return phi, dphi

    @ti.func
    def _kernel_pair(self, i, k, pressure: ti.template()):
        """Acceleration of fluid particle i due to kernel-mode metaball k (with
        ``pressure``, static, its pressure part only).

        The metaball is the smoothed indicator of its disc, rho_k(x) = rho0 Phi(|x - X_k| - R)
        (kernels spread over its surface, the paper's fig. 4). The SPH pressure force
        of the continuous solid, with its pressure mirrored from the fluid, is then
        -(2 P_i / rho_i^2) grad rho_k; the viscous terms use the rim distance.
        """
        ps = self.ps
        res = ti.Vector.zero(ti.f32, self.dim)
        rij = self.domain.nearest_image(ps.x[i] - self.X[k])
        r = rij.norm()
        d = r - self.R[k]
        if d < self.support and r > 0.0:
            e = rij / r
            _, dphi = self._surface(d)
            grad = self.rho0 * dphi * e  # grad rho_k at x_i
            rho_i = ps.rho[i]
            res = -2.0 * ps.p[i] / (rho_i * rho_i) * grad
            if ti.static(not pressure):
                vik = ps.v[i] - self.V[k]
                dc = ti.max(d, 0.5 * self.h)
                r2e = dc * dc + self.eta2
                vr = vik.dot(e) * dc
                if ti.static(self.alpha > 0.0):
                    if vr < 0.0:
                        res += self.alpha * self.c0 * self.h * vr / (r2e * rho_i) * grad
                if ti.static(self.nu > 0.0):
                    res += 2.0 * self.nu / rho_i * dc * grad.dot(e) / r2e * vik
        return res

    @ti.func
    def kernel_density(self, i) -> ti.f32:
        """Density that kernel-mode metaballs add at fluid particle i."""
        rho = 0.0
        for k in range(self.n):
            if self.kernel_coupled[k] == 1:
                d = self.domain.nearest_image(self.ps.x[i] - self.X[k]).norm() - self.R[k]
                if d < self.support:
                    phi, _ = self._surface(d)
                    rho += self.rho0 * phi
        return rho

    @ti.func
    def kernel_accel(self, i):
        """Acceleration that kernel-mode metaballs exert on fluid particle i."""
        acc = ti.Vector.zero(ti.f32, self.dim)
        for k in range(self.n):
            if self.kernel_coupled[k] == 1:
                acc += self._kernel_pair(i, k, False)
        return acc

    @ti.func
    def _kernel_reaction(self, pressure: ti.template()):
        """Each kernel-mode metaball's reaction from the fluid, in KERNEL_BLOCKS partial
        sums (a fixed order: deterministic), into ``_part``."""
        ps = self.ps
        chunk = (ps.n + KERNEL_BLOCKS - 1) // KERNEL_BLOCKS
        for k, blk in ti.ndrange(self.n, KERNEL_BLOCKS):
            f = ti.Vector.zero(ti.f32, self.dim)
            if self.kernel_coupled[k] == 1:
                for i in range(blk * chunk, ti.min((blk + 1) * chunk, ps.n)):
                    if ps.kind[i] == FLUID:
                        f -= ps.mass[i] * self._kernel_pair(i, k, pressure)
            self._part[k, blk] = f

    # ------------------------------------------------------------ forces
    @ti.func
    def _skin_share(self, k, end: ti.template(), fb_of: ti.template()):
        """Force that the skin of link (k, k+1) passes to its metaball k (end 0) or k+1 (1).

        A skin particle's force F at (sigma, q) goes to the two ends in the ratio
        1 - sigma : sigma, and its moment q (n x F) about the axis as the couple
        +-(q (n x F) / |d|) n on k+1 and k. Linear and angular momentum are kept
        exactly, and the work matches the particle's velocity (``place_particles``).
        ``fb_of``: the particles' forces (``ps.fb``, or a part of them).
        """
        ps = self.ps
        f = ti.Vector.zero(ti.f32, self.dim)
        if self.skin_hi[k] > self.skin_lo[k]:
            # each unpacked name its own: one name for the scalar turn rate and the
            # vector dv stored a vector into a scalar, which LLVM refuses unless
            # Taichi's advanced optimisation removed the dead store first
            d, n, _turn, _dv = self._link(k)
            inv_len = 1.0 / d.norm()
            for pid in range(self.skin_lo[k], self.skin_hi[k]):
                fb = fb_of[ps.where[pid]]
                sq = ps.offset[pid]
                couple = sq[1] * (n[0] * fb[1] - n[1] * fb[0]) * inv_len * n
                if ti.static(end == 0):
                    f += (1.0 - sq[0]) * fb - couple
                else:
                    f += sq[0] * fb + couple
        return f

    @ti.func
    def _skin_share_3d(self, k, end: ti.template(), fb_of: ti.template()):
        """3D: the force and the spin torque that the skin of link (k, k+1) passes to
        metaball k (end 0) or k+1 (1). A skin particle at x(X_k, X_k+1) = X_k + sigma d
        + q1 n1(d) + q2 n2(d) passes its force F as the transpose of its Jacobian:
        sigma F + q1 (dn1/dd)^T F + q2 (dn2/dd)^T F to k+1 and the rest to k, so the
        force and the work match the particle's velocity (``place_particles``). These
        act on the axis and cannot carry the particle's moment about it,
        e . ((q1 n1 + q2 n2) x F), which goes to the two spheres' spin, 1 - sigma :
        sigma."""
        ps = self.ps
        f, tau = ti.Vector.zero(ti.f32, 3), ti.Vector.zero(ti.f32, 3)
        if self.skin_hi[k] > self.skin_lo[k]:
            d, _dv, e, n1, n2, _n1_dot, _n2_dot = self._link_3d(k)
            n = self.plane_normal[k]
            m_len, d_len = n.cross(d).norm(), d.norm()
            for pid in range(self.skin_lo[k], self.skin_hi[k]):
                fb = fb_of[ps.where[pid]]
                sq = ps.offset[pid]
                # (dn1/dd)^T y = -N x ((I - n1 n1^T) y) / |N x d|
                g1 = -n.cross(self._along_n1(n1, m_len, fb))
                c = n1.cross(fb)
                g2 = -n.cross(self._along_n1(n1, m_len, fb.cross(e))) + (c - e * e.dot(c)) / d_len
                share = sq[0] * fb + sq[1] * g1 + sq[2] * g2
                axial = e.dot((sq[1] * n1 + sq[2] * n2).cross(fb)) * e
                if ti.static(end == 0):
                    f += fb - share
                    tau += (1.0 - sq[0]) * axial
                else:
                    f += share
                    tau += sq[0] * axial
        return f, tau

    @ti.func
    def _fluid_forces(self):
        """Ff and tau: the fluid's force and torque on every metaball."""
        self._sum_fluid_forces(self.ps.fb, self.Ff, self.tau)

    @ti.func
    def pressure_forces(self, fbp: ti.template()):
        """Ff_p and tau_p: the pressure part of Ff and tau, from the body particles'
        pressure forces ``fbp`` (``FluidModel.pressure_reactions``); kernel-mode
        metaballs' from their rim kernel's pressure term."""
        if ti.static(self.has_kernel):
            self._kernel_reaction(True)
        self._sum_fluid_forces(fbp, self.Ff_p, self.tau_p)

    @ti.func
    def _sum_fluid_forces(self, fb_of: ti.template(), force: ti.template(), torque: ti.template()):
        """Each metaball's force and torque from its particles' forces ``fb_of`` and
        its share of its links' skin (boundary mode), or its partial sums (kernel)."""
        ps = self.ps
        ti.loop_config(serialize=self.serial)
        for k in range(self.n):
            f = ti.Vector.zero(ti.f32, self.dim)
            tau = self.spin_zero()
            if self.kernel_coupled[k] == 1:
                for blk in range(KERNEL_BLOCKS):
                    f += self._part[k, blk]
            else:
                for pid in range(self.disc_lo[k], self.disc_hi[k]):
                    s = ps.where[pid]
                    fb = fb_of[s]
                    d = self.rot(self.phi[k], ps.offset[pid])
                    f += fb
                    tau += self.moment(d, fb)
                if ti.static(self.has_skin and self.dim == 2):
                    if self.next[k] >= 0:
                        f += self._skin_share(k, 0, fb_of)
                    if self.prev[k] >= 0:
                        f += self._skin_share(self.prev[k], 1, fb_of)
                elif ti.static(self.has_skin):
                    if self.next[k] >= 0:
                        df, dtau = self._skin_share_3d(k, 0, fb_of)
                        f += df
                        tau += dtau
                    if self.prev[k] >= 0:
                        df, dtau = self._skin_share_3d(self.prev[k], 1, fb_of)
                        f += df
                        tau += dtau
            force[k] = f
            torque[k] = tau
