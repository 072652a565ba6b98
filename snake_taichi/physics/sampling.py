"""The fluid sampled at arbitrary points: Shepard-normalised SPH interpolation.

f(x) = sum_j V_j f_j W(|x - x_j|, h) / sum_j V_j W(|x - x_j|, h), V_j = m_j / rho_j,
over fluid particles j (Monaghan 2005, Rep. Prog. Phys. 68, sec. 2 eq. 2.5; the
Shepard denominator makes a uniform field exact however incomplete the support, for
example beside a wall or a body). The probes of ``[[probes]]`` use it.
"""

import numpy as np
import taichi as ti

from .particles import FLUID

# columns of the accumulator: the Shepard weight, then V W times p, rho and v
_WEIGHT, _P, _RHO, _V = 0, 1, 2, 3


@ti.data_oriented
class Sampler:
    """Interpolates p, rho and v at a batch of points (any number, any call)."""

    def __init__(self, ps, kernel, domain) -> None:
        self.ps, self.kernel, self.domain, self.dim = ps, kernel, domain, ps.dim

    @ti.kernel
    def _accumulate(self, pts: ti.types.ndarray(), acc: ti.types.ndarray()):
        support = self.kernel.support
        for i in range(self.ps.n):
            if self.ps.kind[i] == FLUID:
                xi = self.ps.x[i]
                vol = self.ps.mass[i] / self.ps.rho[i]
                for k in range(pts.shape[0]):
                    d = ti.Vector([xi[a] - pts[k, a] for a in ti.static(range(self.dim))])
                    d = self.domain.nearest_image(d)
                    r = d.norm()
                    if r < support:
                        w = vol * self.kernel.w(r)
                        acc[k, _WEIGHT] += w
                        acc[k, _P] += w * self.ps.p[i]
                        acc[k, _RHO] += w * self.ps.rho[i]
                        for a in ti.static(range(self.dim)):
                            acc[k, _V + a] += w * self.ps.v[i][a]

    def sample(self, points: np.ndarray) -> dict[str, np.ndarray]:
        """p (Pa), rho (kg/m^dim) and v (m/s) at ``points`` (P, dim), and ``weight``, the
        Shepard sum (about 1 inside the fluid; NaN values where no fluid is in reach)."""
        pts = np.ascontiguousarray(np.asarray(points, dtype=np.float32).reshape(-1, self.dim))
        acc = np.zeros((len(pts), _V + self.dim), dtype=np.float32)
        if len(pts):
            self._accumulate(pts, acc)
        acc = acc.astype(np.float64)
        weight = acc[:, _WEIGHT]
        with np.errstate(invalid="ignore", divide="ignore"):
            norm = np.where(weight > 0, 1.0 / weight, np.nan)
        return {
            "p": acc[:, _P] * norm,
            "rho": acc[:, _RHO] * norm,
            "v": acc[:, _V:] * norm[:, None],
            "weight": weight,
        }
