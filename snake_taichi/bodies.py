"""Metaball chains: springs, bending, contact, the paper's harmonic gait and fluid coupling.

Each metaball is a rigid disc (centre X, angle phi) integrated with velocity Verlet
like the fluid. Forces on metaball k (all per metaball, gathered without atomics so
that sums are deterministic):
- fluid: boundary mode sums the forces on its Akinci boundary particles (and their
  torque), plus its share of the skin particles on its two links (see ``_skin_share``);
  kernel mode sums the paper-style kernel pair forces (see ``kernel_accel``);
- springs to its chain neighbours, F = k (d - L0) e + c ((v_j - v_k) . e) e;
- bending, an angular spring E = kb (theta - theta*)^2 / 2 on the turning angle of
  each joint (theta* = 0 but in curvature mode);
- contact, a penalty k_c (R_k + R_j - d) on any overlapping metaball;
- the gait, in force mode F = -A M omega^2 sin(omega t + theta_i) n (paper, section
  3.2), with theta_i = -i * phase_lag so the wave runs from the head (i = 0) to the
  tail, less its net force and moment when it is internal (``_chain_net``); in
  curvature mode the bending springs are the muscles: joint i's rest angle is
  kappa_i ds sin(omega t + theta_i), plus the heading hold's turning curvature
  (``_rest_angle``), so the gait is internal by construction;
- gravity M g; reflecting walls act on the disc's rim, particle walls by penalty.
"""

import math

import numpy as np
import taichi as ti

from .derived import SPRING_DT, Derived, spring_constants
from .kernels import Kernel, shape_numpy, sigma
from .layout import Chain, Layout, gait_amplitudes, gait_envelope
from .particles import BODY, FLUID, Particles
from .schema import WALL_NAMES, Scene

CONTACT_FACTOR = 1.0  # contact stiffness / spring stiffness
KERNEL_BLOCKS = 64  # fluid blocks of the deterministic kernel-mode force reduction
SURFACE_SAMPLES = 257  # table of the rim kernel Phi over [-2h, 2h]


def surface_kernel(kind: str, h: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Phi(s): the 2D kernel's mass beyond a straight rim at signed distance s, and dPhi/ds.

    Phi(s) = int_{u > s} w1(u) du with the marginal w1(u) = int W(sqrt(u^2 + v^2)) dv, so
    Phi(-2h) = 1 (deep inside the solid), Phi(0) = 1/2, Phi(2h) = 0.
    """
    s = np.linspace(-2 * h, 2 * h, n)
    v = np.linspace(-2 * h, 2 * h, 2001)
    f = shape_numpy(kind, np.sqrt(s[:, None] ** 2 + v[None, :] ** 2) / h)
    w1 = sigma(kind, 2) / h**2 * np.trapezoid(f, v, axis=1)
    tail = np.concatenate([[0.0], np.cumsum(0.5 * (w1[1:] + w1[:-1]) * np.diff(s))])
    phi = (tail[-1] - tail) / tail[-1]
    return phi, -w1 / tail[-1]


@ti.data_oriented
class Bodies:
    """All metaballs of a scene, chains stored one after another (head first)."""

    def __init__(
        self, scene: Scene, der: Derived, layout: Layout, ps: Particles, kernel: Kernel
    ) -> None:
        chains = layout.chains
        self.dim, self.ps, self.W = der.dim, ps, kernel
        self.n = max(sum(len(c.radii) for c in chains), 1)
        self.active = bool(chains)
        self.h, self.rho0, self.c0 = der.h, der.rho0, der.c0
        self.alpha, self.nu, self.eta2 = scene.sph.alpha, der.nu, 0.01 * der.h * der.h
        self.gravity = tuple(float(g) for g in scene.sph.gravity)
        dom = scene.domain
        self.lower, self.upper = tuple(dom.lower), tuple(dom.upper)
        self.modes = tuple(getattr(dom.walls, WALL_NAMES[i]) for i in range(2 * self.dim))
        self.length = tuple(dom.upper[a] - dom.lower[a] for a in range(self.dim))
        self.periodic = tuple(self.modes[2 * a] == "periodic" for a in range(self.dim))
        n, dim = self.n, self.dim
        f32v = lambda: ti.Vector.field(dim, ti.f32, n)  # noqa: E731
        f32s = lambda: ti.field(ti.f32, n)  # noqa: E731
        i32s = lambda: ti.field(ti.i32, n)  # noqa: E731
        # --- state
        self.X, self.V = f32v(), f32v()  # centre, m (unwrapped); velocity, m/s
        self.phi, self.omega = f32s(), f32s()  # angle, rad; angular velocity, rad/s
        # --- forces, refreshed every step
        self.F = f32v()  # total force, N
        self.tau = f32s()  # total torque, N m
        self.Ff = f32v()  # fluid force, N
        self.Fa = f32v()  # actuation force, N
        self.power = ti.field(ti.f32, ())  # actuation power sum F_a . V, W
        # --- internal gait: the chain's net acceleration, centre of mass and angular
        # acceleration, at its first metaball (scratch, refreshed every step)
        self._net_acc, self._net_com, self._net_alpha = f32v(), f32v(), f32s()
        self.bend0 = f32s()  # curvature gait: rest turning angle of joint k now, rad
        self.hbar = f32v()  # heading hold: low-passed unit heading, at the first metaball
        self.hcross = f32s()  # heading hold: centre of mass's offset from its line, m
        # --- constants
        self.M, self.I, self.R = f32s(), f32s(), f32s()  # kg, kg m^2, m
        self.phase = f32s()  # gait phase theta_i, rad
        self.amp, self.w = f32s(), f32s()  # gait amplitude A, m; omega, rad/s
        self.cmode = i32s()  # 1: curvature gait, 0: the paper's force gait
        self.kappa = f32s()  # curvature gait: amplitude at joint k, 1/m
        self.hgain, self.htarget = f32s(), f32s()  # heading hold: 1/(m rad); target, rad
        self.hcap = f32s()  # heading hold: largest turning curvature 1/L, 1/m
        self.hline = f32v()  # heading hold: the line's origin, the starting centre of mass
        self.ramp = f32s()  # ramp-up time, s (0 = none)
        self.ks, self.cs, self.kb = f32s(), f32s(), f32s()  # N/m, N s/m, N m/rad
        self.rest = f32s()  # rest distance to the next metaball, m
        self.prev, self.next = i32s(), i32s()  # chain neighbours, -1 at the ends
        self.first, self.last = i32s(), i32s()  # first and last metaball of the chain
        self.internal = i32s()  # 1: remove the chain mean of the actuation
        self.follow = i32s()  # 1: actuation along the local body normal
        self.nfix = f32v()  # fixed transverse direction
        self.kmode = i32s()  # 1: kernel coupling, 0: boundary particles
        self.bp_lo, self.bp_hi = i32s(), i32s()  # pid range of its boundary particles
        self.sk_lo, self.sk_hi = i32s(), i32s()  # pid range of the skin of link (k, k+1)
        self._part = ti.Vector.field(dim, ti.f32, (n, KERNEL_BLOCKS))
        self.support = der.support
        self.tab_ds = 2.0 * der.support / (SURFACE_SAMPLES - 1)
        self.phi_tab = ti.field(ti.f32, SURFACE_SAMPLES)  # Phi(s), s = -2h..2h
        self.dphi_tab = ti.field(ti.f32, SURFACE_SAMPLES)  # dPhi/ds, 1/m
        phi, dphi = surface_kernel(scene.sph.kernel, der.h, SURFACE_SAMPLES)
        self.phi_tab.from_numpy(phi.astype(np.float32))
        self.dphi_tab.from_numpy(dphi.astype(np.float32))
        self.has_kernel = any(c.body.coupling == "kernel" for c in chains) and bool(
            scene.fluid.enabled
        )
        self.has_boundary = any(c.body.coupling == "boundary" for c in chains)
        self.stretch_limit = 0.5
        self.omega_spring = 0.0
        if self.active:
            self._load(der, chains, layout.owner, layout.link)

    # ------------------------------------------------------------ set-up
    def _load(self, der: Derived, chains: list[Chain], owner: np.ndarray, link: np.ndarray) -> None:
        cols: dict[str, list] = {
            k: []
            for k in (
                "X V M I R phase amp w cmode kappa hgain htarget hcap hline hbar ramp ks cs kb "
                "rest prev next first last internal follow nfix kmode bp_lo bp_hi sk_lo sk_hi"
            ).split()
        }
        k0 = 0
        omega_max = 0.0
        for ch in chains:
            b, g = ch.body, ch.body.gait
            nb = len(ch.radii)
            w = 2 * math.pi * g.frequency
            ks, cs = spring_constants(ch.mass, g.frequency, der.dt_acoustic)
            ks = b.stiffness if b.stiffness > 0 else ks
            cs = b.damping if b.damping > 0 else cs
            omega_max = max(omega_max, math.sqrt(2 * CONTACT_FACTOR * ks / ch.mass))
            # a joint's angular spring acts on three metaballs, with |grad theta| up to
            # 2 / ds on the middle one: omega^2 <= kb (1 + 4 + 1) / (M ds^2)
            omega_max = max(omega_max, math.sqrt(6 * b.bending / ch.mass) / b.spacing)
            t = ch.tangent
            nfix = np.array([-t[1], t[0]])
            amps = gait_amplitudes(b)
            curv = g.curvature * gait_envelope(b)
            curving = g.mode == "curvature"
            target = math.atan2(t[1], t[0]) + g.heading
            hcap, hline = 1.0 / ch.length, ch.centres.mean(axis=0)
            for i in range(nb):
                k = k0 + i
                theta = -i * g.phase_lag
                v0 = amps[i] * w * math.cos(theta) if g.start == "velocity" else 0.0
                idx = np.nonzero(owner == k)[0]
                cols["X"].append(ch.centres[i])
                cols["V"].append(v0 * nfix)
                cols["M"].append(ch.mass)
                cols["I"].append(0.5 * ch.mass * ch.radii[i] ** 2)
                cols["R"].append(ch.radii[i])
                cols["phase"].append(theta)
                cols["amp"].append(0.0 if curving else amps[i])
                cols["w"].append(w)
                cols["cmode"].append(int(curving))
                cols["kappa"].append(curv[i] if curving else 0.0)
                cols["hgain"].append(g.heading_gain)
                cols["htarget"].append(target)
                cols["hcap"].append(hcap)
                cols["hline"].append(hline)
                cols["hbar"].append(t)
                ramp = g.ramp_cycles / g.frequency if g.start == "ramp" and w > 0 else 0.0
                cols["ramp"].append(ramp)
                cols["ks"].append(ks)
                cols["cs"].append(cs)
                cols["kb"].append(b.bending)
                cols["rest"].append(b.spacing)
                cols["prev"].append(k - 1 if i > 0 else -1)
                cols["next"].append(k + 1 if i < nb - 1 else -1)
                cols["first"].append(k0)
                cols["last"].append(k0 + nb - 1)
                cols["internal"].append(int(g.internal and not curving))
                cols["follow"].append(int(g.direction == "normal"))
                cols["nfix"].append(nfix)
                cols["kmode"].append(int(b.coupling == "kernel"))
                cols["bp_lo"].append(int(idx[0]) if len(idx) else 0)
                cols["bp_hi"].append(int(idx[-1]) + 1 if len(idx) else 0)
                sk = np.nonzero(link == k)[0]
                cols["sk_lo"].append(int(sk[0]) if len(sk) else 0)
                cols["sk_hi"].append(int(sk[-1]) + 1 if len(sk) else 0)
            k0 += nb
        self.omega_spring = omega_max
        # one kernel stores every column (a from_numpy per field is a kernel each, ~20 ms
        # of every start): the f32 and the i32 fields side by side in one table each, a
        # vector field over dim columns; _columns holds (field, first column, width)
        tables: dict[str, list[np.ndarray]] = {"f32": [], "i32": []}
        self._columns: dict[str, list[tuple[ti.Field, int, int]]] = {"f32": [], "i32": []}
        width = {"f32": 0, "i32": 0}
        for name, values in cols.items():
            field = getattr(self, name)
            dtype = "f32" if field.dtype == ti.f32 else "i32"
            arr = np.asarray(values).reshape(self.n, -1)
            self._columns[dtype].append((field, width[dtype], arr.shape[1]))
            tables[dtype].append(arr)
            width[dtype] += arr.shape[1]
        self._store(
            np.concatenate(tables["f32"], axis=1).astype(np.float32),
            np.concatenate(tables["i32"], axis=1).astype(np.int32),
        )

    @ti.kernel
    def _store(
        self,
        f: ti.types.ndarray(dtype=ti.f32, ndim=2),
        i: ti.types.ndarray(dtype=ti.i32, ndim=2),
    ):
        """The metaballs' constants and initial state from :meth:`_load`'s columns."""
        for k in range(self.n):
            for field, col, width in ti.static(self._columns["f32"]):
                if ti.static(width == 1):
                    field[k] = f[k, col]
                else:
                    for d in ti.static(range(width)):
                        field[k][d] = f[k, col + d]
            for field, col, _ in ti.static(self._columns["i32"]):
                field[k] = i[k, col]
            self.phi[k] = 0.0
            self.omega[k] = 0.0

    def dt_limit(self) -> float:
        """Largest stable step for the springs and contacts, s (inf without bodies)."""
        return SPRING_DT / self.omega_spring if self.omega_spring > 0 else math.inf

    # ------------------------------------------------------------ kinematics
    @ti.func
    def rot(self, phi: ti.f32, d):
        c, s = ti.cos(phi), ti.sin(phi)
        return ti.Vector([c * d[0] - s * d[1], s * d[0] + c * d[1]])

    @ti.func
    def min_image(self, r):
        for a in ti.static(range(self.dim)):
            if ti.static(self.periodic[a]):
                r[a] -= self.length[a] * ti.round(r[a] / self.length[a])
        return r

    @ti.func
    def kick(self, dt):
        """Half kick: V += F/M dt, omega += tau/I dt."""
        for k in range(self.n):
            self.V[k] += self.F[k] / self.M[k] * dt
            self.omega[k] += self.tau[k] / self.I[k] * dt

    @ti.func
    def drift(self, dt):
        """Drift the centres and angles; reflecting walls act on each disc's rim."""
        for k in range(self.n):
            self.X[k] += self.V[k] * dt
            self.phi[k] += self.omega[k] * dt
            for a in ti.static(range(self.dim)):
                r = self.R[k]
                if ti.static(self.modes[2 * a] == "reflect"):
                    if self.X[k][a] < self.lower[a] + r:
                        self.X[k][a] = 2.0 * (self.lower[a] + r) - self.X[k][a]
                        self.V[k][a] = ti.abs(self.V[k][a])
                if ti.static(self.modes[2 * a + 1] == "reflect"):
                    if self.X[k][a] > self.upper[a] - r:
                        self.X[k][a] = 2.0 * (self.upper[a] - r) - self.X[k][a]
                        self.V[k][a] = -ti.abs(self.V[k][a])
        for k in range(self.n):
            if self.hgain[k] > 0.0 and k == self.first[k]:
                # first-order low-pass, time constant half a gait period: the hold
                # sees the swimming direction, and the body's swing (+-10 deg on the
                # HD snake) is cut to +-3 deg
                rate = ti.min(dt * self.w[k] / math.pi, 1.0)
                self.hbar[k] += rate * (self._heading(k) - self.hbar[k])
                c = ti.Vector.zero(ti.f32, self.dim)
                for j in range(k, self.last[k] + 1):
                    c += self.X[j]
                c = c / (self.last[k] - k + 1) - self.hline[k]
                a = self.htarget[k]
                self.hcross[k] = c[1] * ti.cos(a) - c[0] * ti.sin(a)

    @ti.func
    def centre_x(self) -> ti.f32:
        """x of the first chain's centre of mass, m (unwrapped)."""
        c, m = 0.0, 0.0
        ti.loop_config(serialize=True)
        for j in range(self.last[0] + 1):
            c += self.M[j] * self.X[j][0]
            m += self.M[j]
        return c / m

    @ti.func
    def _heading(self, k0):
        """Unit heading of the chain that starts at k0: its mean link direction, tail to head."""
        s = ti.Vector.zero(ti.f32, self.dim)
        for j in range(k0, self.last[k0]):
            d = self.X[j] - self.X[j + 1]
            s += d / ti.max(d.norm(), 1e-12)
        return s / ti.max(s.norm(), 1e-12)

    @ti.func
    def _link(self, k):
        """Link (k, next k): d, unit normal n (d turned +90 deg), turn rate (d x dv)/|d|^2, dv."""
        d = self.X[self.next[k]] - self.X[k]
        dv = self.V[self.next[k]] - self.V[k]
        r2 = d.norm_sqr()
        n = ti.Vector([-d[1], d[0]]) / ti.sqrt(r2)
        return d, n, (d[0] * dv[1] - d[1] * dv[0]) / r2, dv

    @ti.func
    def place_particles(self):
        """Move each disc's boundary particles rigidly with it, and each skin particle
        with its link: x = X_k + sigma (X_k+1 - X_k) + q n, so it stays at the same
        fraction of the link and distance from its axis as the link stretches and turns.
        """
        ps = self.ps
        for i in range(ps.n):
            if ps.kind[i] == BODY:
                pid = ps.pid[i]
                k = ps.owner[pid]
                x, v = ti.Vector.zero(ti.f32, self.dim), ti.Vector.zero(ti.f32, self.dim)
                if k >= 0:
                    d = self.rot(self.phi[k], ps.offset[pid])
                    x = self.X[k] + d
                    v = self.V[k] + self.omega[k] * ti.Vector([-d[1], d[0]])
                else:
                    k = ps.link[pid]
                    sq = ps.offset[pid]
                    d, n, wl, dv = self._link(k)
                    x = self.X[k] + sq[0] * d + sq[1] * n
                    v = self.V[k] + sq[0] * dv + sq[1] * wl * ti.Vector([-n[1], n[0]])
                for a in ti.static(range(self.dim)):
                    if ti.static(self.periodic[a]):
                        x[a] = self.lower[a] + (x[a] - self.lower[a]) % self.length[a]
                ps.x[i] = x
                ps.v[i] = v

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
    def _kernel_pair(self, i, k):
        """Acceleration of fluid particle i due to kernel-mode metaball k.

        The metaball is the smoothed indicator of its disc, rho_k(x) = rho0 Phi(|x - X_k| - R)
        (kernels spread over its surface, the paper's fig. 4). The SPH pressure force
        of the continuous solid, with its pressure mirrored from the fluid, is then
        -(2 P_i / rho_i^2) grad rho_k; the viscous terms use the rim distance.
        """
        ps = self.ps
        res = ti.Vector.zero(ti.f32, self.dim)
        rij = self.min_image(ps.x[i] - self.X[k])
        r = rij.norm()
        d = r - self.R[k]
        if d < self.support and r > 0.0:
            e = rij / r
            _, dphi = self._surface(d)
            grad = self.rho0 * dphi * e  # grad rho_k at x_i
            rho_i = ps.rho[i]
            res = -2.0 * ps.p[i] / (rho_i * rho_i) * grad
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
            if self.kmode[k] == 1:
                d = self.min_image(self.ps.x[i] - self.X[k]).norm() - self.R[k]
                if d < self.support:
                    phi, _ = self._surface(d)
                    rho += self.rho0 * phi
        return rho

    @ti.func
    def kernel_accel(self, i):
        """Acceleration that kernel-mode metaballs exert on fluid particle i."""
        acc = ti.Vector.zero(ti.f32, self.dim)
        for k in range(self.n):
            if self.kmode[k] == 1:
                acc += self._kernel_pair(i, k)
        return acc

    @ti.func
    def _kernel_reaction(self):
        ps = self.ps
        chunk = (ps.n + KERNEL_BLOCKS - 1) // KERNEL_BLOCKS
        for k, blk in ti.ndrange(self.n, KERNEL_BLOCKS):
            f = ti.Vector.zero(ti.f32, self.dim)
            if self.kmode[k] == 1:
                for i in range(blk * chunk, ti.min((blk + 1) * chunk, ps.n)):
                    if ps.kind[i] == FLUID:
                        f -= ps.mass[i] * self._kernel_pair(i, k)
            self._part[k, blk] = f

    # ------------------------------------------------------------ forces
    @ti.func
    def _skin_share(self, k, end: ti.template()):
        """Force that the skin of link (k, k+1) passes to its metaball k (end 0) or k+1 (1).

        A skin particle's force F at (sigma, q) goes to the two ends in the ratio
        1 - sigma : sigma, and its moment q (n x F) about the axis as the couple
        +-(q (n x F) / |d|) n on k+1 and k. Linear and angular momentum are kept
        exactly, and the work matches the particle's velocity (``place_particles``).
        """
        ps = self.ps
        f = ti.Vector.zero(ti.f32, self.dim)
        if self.sk_hi[k] > self.sk_lo[k]:
            d, n, _, _ = self._link(k)
            inv_len = 1.0 / d.norm()
            for pid in range(self.sk_lo[k], self.sk_hi[k]):
                fb = ps.fb[ps.where[pid]]
                sq = ps.offset[pid]
                couple = sq[1] * (n[0] * fb[1] - n[1] * fb[0]) * inv_len * n
                if ti.static(end == 0):
                    f += (1.0 - sq[0]) * fb - couple
                else:
                    f += sq[0] * fb + couple
        return f

    @ti.func
    def _spring(self, k, j, rest):
        """Force on k from the spring to j."""
        d = self.X[j] - self.X[k]
        dist = d.norm()
        e = d / ti.max(dist, 1e-12)
        dv = (self.V[j] - self.V[k]).dot(e)
        return (self.ks[k] * (dist - rest) + self.cs[k] * dv) * e

    @ti.func
    def _bend(self, j, k):
        """Force on metaball k from the angular spring at joint j (j-1, j, j+1)."""
        f = ti.Vector.zero(ti.f32, self.dim)
        a, c = self.prev[j], self.next[j]
        if a >= 0 and c >= 0 and self.kb[j] > 0.0:
            u = self.X[j] - self.X[a]
            w = self.X[c] - self.X[j]
            theta = ti.atan2(u[0] * w[1] - u[1] * w[0], u.dot(w))
            pu = ti.Vector([-u[1], u[0]]) / u.norm_sqr()
            pw = ti.Vector([-w[1], w[0]]) / w.norm_sqr()
            grad = ti.Vector.zero(ti.f32, self.dim)
            if k == a:
                grad = pu
            elif k == j:
                grad = -pu - pw
            elif k == c:
                grad = pw
            f = -self.kb[j] * (theta - self.bend0[j]) * grad
        return f

    @ti.func
    def _normal(self, k):
        n = self.nfix[k]
        if self.follow[k] == 1:
            a = self.prev[k] if self.prev[k] >= 0 else k
            c = self.next[k] if self.next[k] >= 0 else k
            t = self.X[a] - self.X[c]
            t /= ti.max(t.norm(), 1e-12)
            n = ti.Vector([-t[1], t[0]])
        return n

    @ti.func
    def _ramp(self, k, t: ti.f32) -> ti.f32:
        """Smooth start of the gait, (1 - cos(pi t / T)) / 2 for t < T; 1 without a ramp."""
        ramp = 1.0
        if self.ramp[k] > 0.0 and t < self.ramp[k]:
            ramp = 0.5 * (1.0 - ti.cos(math.pi * t / self.ramp[k]))
        return ramp

    @ti.func
    def _gait(self, k, t: ti.f32):
        """The paper's harmonic force on metaball k at time t (zero in curvature mode)."""
        s = ti.sin(self.w[k] * t + self.phase[k]) * self._ramp(k, t)
        return -self.amp[k] * self.M[k] * self.w[k] * self.w[k] * s * self._normal(k)

    @ti.func
    def _rest_angle(self, j, t: ti.f32) -> ti.f32:
        """Curvature gait: the rest turning angle of joint j at time t, rad.

        theta*_j = ds (kappa_j sin(omega t + theta_j) ramp + kappa_h): the midline
        curvature wave of Gazzola et al. (2011) at the joints, running from head to
        tail like the force gait's, plus the heading hold's
        turning curvature kappa_h = clamp(g e, -1/L, 1/L): at most a turning circle of
        one body length's radius, a fraction of the gait's own curvature. The error
        e = psi - psi_t + atan(d / L) of the low-passed heading psi steers onto the
        line through the starting centre of mass at the heading psi_t (line-of-sight
        guidance, lookahead L; d the centre's offset to the line's left), so a
        swimmer that crabs is brought back onto its course. A positive kappa_h bends
        the body counter-clockwise from head to tail, so the head, swimming along
        that arc, turns clockwise.
        """
        kap = self.kappa[j] * ti.sin(self.w[j] * t + self.phase[j]) * self._ramp(j, t)
        if self.hgain[j] > 0.0:
            h0 = self.first[j]
            h = self.hbar[h0]
            d = self.hcross[h0] * self.hcap[j]  # offset in body lengths
            e = ti.atan2(h[1], h[0]) - self.htarget[j] + ti.atan2(d, 1.0)
            e -= 2.0 * math.pi * ti.round(e / (2.0 * math.pi))
            kap += ti.math.clamp(self.hgain[j] * e, -self.hcap[j], self.hcap[j])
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
        tau, inertia = 0.0, 0.0
        for j in range(k0, self.last[k0] + 1):
            r = self.X[j] - c
            g = self.Fa[j] - self.M[j] * acc
            tau += r[0] * g[1] - r[1] * g[0]
            inertia += self.M[j] * r.norm_sqr()
        alpha = 0.0
        if inertia > 0.0:
            alpha = tau / inertia
        self._net_acc[k0] = acc
        self._net_com[k0] = c
        self._net_alpha[k0] = alpha

    @ti.func
    def _forces(self, t):
        ps = self.ps
        for k in range(self.n):
            f = ti.Vector.zero(ti.f32, self.dim)
            tau = 0.0
            if self.kmode[k] == 1:
                for blk in range(KERNEL_BLOCKS):
                    f += self._part[k, blk]
            else:
                for pid in range(self.bp_lo[k], self.bp_hi[k]):
                    s = ps.where[pid]
                    fb = ps.fb[s]
                    d = self.rot(self.phi[k], ps.offset[pid])
                    f += fb
                    tau += d[0] * fb[1] - d[1] * fb[0]
                if self.next[k] >= 0:
                    f += self._skin_share(k, 0)
                if self.prev[k] >= 0:
                    f += self._skin_share(self.prev[k], 1)
            self.Ff[k] = f
            self.tau[k] = tau
        for k in range(self.n):
            self.Fa[k] = self._gait(k, t)
            if self.cmode[k] == 1:
                self.bend0[k] = self._rest_angle(k, t)
        for k in range(self.n):
            if self.internal[k] == 1 and k == self.first[k]:
                self._chain_net(k)
        for k in range(self.n):
            if self.internal[k] == 1:
                h = self.first[k]
                r = self.X[k] - self._net_com[h]
                rigid = self._net_acc[h] + self._net_alpha[h] * ti.Vector([-r[1], r[0]])
                self.Fa[k] -= self.M[k] * rigid
        for k in range(self.n):
            bend = ti.Vector.zero(ti.f32, self.dim)
            for j in range(ti.max(self.first[k], k - 1), ti.min(self.last[k], k + 1) + 1):
                bend += self._bend(j, k)
            if self.cmode[k] == 1:  # the bending springs are the muscles
                self.Fa[k] = bend
                bend = ti.Vector.zero(ti.f32, self.dim)
            f = self.Ff[k] + self.Fa[k] + bend + self.M[k] * ti.Vector(self.gravity, dt=ti.f32)
            if self.prev[k] >= 0:
                f += self._spring(k, self.prev[k], self.rest[self.prev[k]])
            if self.next[k] >= 0:
                f += self._spring(k, self.next[k], self.rest[k])
            for j in range(self.n):
                if j != k:
                    d = self.X[k] - self.X[j]
                    dist = d.norm()
                    gap = self.R[k] + self.R[j] - dist
                    if gap > 0.0:
                        f += CONTACT_FACTOR * self.ks[k] * gap * d / ti.max(dist, 1e-12)
            for a in ti.static(range(self.dim)):
                r = self.R[k]
                if ti.static(self.modes[2 * a] == "particles"):
                    gap = self.lower[a] + r - self.X[k][a]
                    if gap > 0.0:
                        f[a] += CONTACT_FACTOR * self.ks[k] * gap
                if ti.static(self.modes[2 * a + 1] == "particles"):
                    gap = self.X[k][a] - (self.upper[a] - r)
                    if gap > 0.0:
                        f[a] -= CONTACT_FACTOR * self.ks[k] * gap
            self.F[k] = f
        p = 0.0
        ti.loop_config(serialize=True)
        for k in range(self.n):
            p += self.Fa[k].dot(self.V[k])
        self.power[None] = p

    @ti.func
    def update_forces(self, t):
        """All forces and torques on the metaballs at time t (fluid forces already known)."""
        if ti.static(self.has_kernel):
            self._kernel_reaction()
        self._forces(t)

    @ti.func
    def max_stretch(self, out: ti.template()):
        """Largest |d - L0| / L0 over the chain links, into the 0-d field ``out``."""
        for k in range(self.n):
            if self.next[k] >= 0:
                d = (self.X[self.next[k]] - self.X[k]).norm()
                ti.atomic_max(out[None], ti.abs(d - self.rest[k]) / self.rest[k])
