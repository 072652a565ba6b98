"""SPH smoothing kernels W(r, h) and their gradients, normalised for 1D, 2D and 3D.

Both kernels have compact support 2h.
- Cubic spline M4 (Monaghan & Lattanzio 1985; the paper's section 2.2, with its
  (2 - v)^2 typo corrected to (2 - v)^3). sigma_d = 2/3, 10/(7 pi), 1/pi over h^d.
- Wendland C2 (Wendland 1995; Dehnen & Aly 2012, table 1, rescaled to support 2h):
  1D  W = 5/(8h)        (1 - q/2)^3 (1 + 3q/2)
  2D+ W = sigma_d/h^d   (1 - q/2)^4 (1 + 2q),  sigma_2 = 7/(4 pi), sigma_3 = 21/(16 pi).
"""

import taichi as ti

from ..config.derived import SUPPORT
from ..setup.kernel_shapes import sigma


@ti.func
def cubic_f(q: ti.f32) -> ti.f32:
    """M4 shape f(q), q = r / h."""
    a, b = ti.max(2.0 - q, 0.0), ti.max(1.0 - q, 0.0)
    return 0.25 * a * a * a - b * b * b


@ti.func
def cubic_df(q: ti.f32) -> ti.f32:
    """df/dq of the M4 shape."""
    a, b = ti.max(2.0 - q, 0.0), ti.max(1.0 - q, 0.0)
    return 3.0 * b * b - 0.75 * a * a


@ti.func
def wendland_f(q: ti.f32, dim: ti.template()) -> ti.f32:
    """Wendland C2 shape on support 2h (C2 in 2D/3D, its 1D analogue in 1D)."""
    t = ti.max(1.0 - 0.5 * q, 0.0)
    res = 0.0
    if ti.static(dim == 1):
        res = t * t * t * (1.0 + 1.5 * q)
    else:
        res = t * t * t * t * (1.0 + 2.0 * q)
    return res


@ti.func
def wendland_df(q: ti.f32, dim: ti.template()) -> ti.f32:
    """df/dq of the Wendland C2 shape."""
    t = ti.max(1.0 - 0.5 * q, 0.0)
    res = 0.0
    if ti.static(dim == 1):
        res = -3.0 * q * t * t
    else:
        res = -5.0 * q * t * t * t
    return res


@ti.data_oriented
class Kernel:
    """W(r) and grad W for one kernel kind, dimension and smoothing length."""

    def __init__(self, kind: str, dim: int, h: float) -> None:
        if kind not in ("cubic", "wendland"):
            raise ValueError(f"unknown kernel {kind!r}")
        self.kind, self.dim, self.h = kind, dim, h
        self.sigma = sigma(kind, dim)
        self.norm = self.sigma / h**dim
        self.grad_norm = self.norm / h
        self.support = SUPPORT * h
        self.r_min = 1e-12 * h  # below this r is treated as 0 (grad W = 0)

    @ti.func
    def w(self, r: ti.f32) -> ti.f32:
        """W(r, h) at the fluid's smoothing length."""
        q = r / self.h
        res = 0.0
        if ti.static(self.kind == "cubic"):
            res = self.norm * cubic_f(q)
        else:
            res = self.norm * wendland_f(q, self.dim)
        return res

    @ti.func
    def dw(self, r: ti.f32) -> ti.f32:
        """dW/dr at the fluid's smoothing length (zero at r = 0 and beyond the support)."""
        q = r / self.h
        df = 0.0
        if ti.static(self.kind == "cubic"):
            df = cubic_df(q)
        else:
            df = wendland_df(q, self.dim)
        return self.grad_norm * df

    @ti.func
    def grad(self, rij, r: ti.f32):
        """grad_i W at the fluid's smoothing length, for rij = x_i - x_j of length r."""
        return (self.dw(r) / ti.max(r, self.r_min)) * rij
