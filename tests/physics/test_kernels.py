"""Kernel normalisation, partition of unity and gradient moments in 1D, 2D and 3D."""

import itertools

import numpy as np
import pytest
import taichi as ti

from snake_taichi.physics import backend
from snake_taichi.physics.kernels import Kernel


def evaluate(kind: str, dim: int, h: float, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """W and grad W of a Taichi kernel at offsets r (M x dim)."""
    backend.init("cpu")
    ker = Kernel(kind, dim, h)
    n = len(r)
    rf = ti.Vector.field(dim, ti.f32, n)
    wf = ti.field(ti.f32, n)
    gf = ti.Vector.field(dim, ti.f32, n)
    rf.from_numpy(r.astype(np.float32))

    @ti.kernel
    def run():
        for i in range(n):
            d = rf[i].norm()
            wf[i] = ker.w(d)
            gf[i] = ker.grad(rf[i], d)

    run()
    return wf.to_numpy().astype(np.float64), gf.to_numpy().astype(np.float64)


def lattice_offsets(dim: int, dx: float, reach: float, shift: float = 0.0) -> np.ndarray:
    n = int(np.ceil(reach / dx)) + 1
    axis = (np.arange(-n, n + 1) + shift) * dx
    pts = np.array(list(itertools.product(axis, repeat=dim)))
    return pts


@pytest.mark.parametrize("kind", ["cubic", "wendland"])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_normalisation_by_quadrature(kind: str, dim: int) -> None:
    # midpoint rule on a grid 1/40 of h: the kernels are C1/C2, so the quadrature
    # error is far below the 1e-3 tolerance; a wrong sigma_d is off by >10%.
    h = 1.0
    dq = h / (40 if dim < 3 else 16)
    r = lattice_offsets(dim, dq, 2.0 * h, shift=0.5)
    w, _ = evaluate(kind, dim, h, r)
    assert abs(w.sum() * dq**dim - 1.0) < 2e-3


@pytest.mark.parametrize("kind", ["cubic", "wendland"])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_lattice_moments(kind: str, dim: int) -> None:
    # On a lattice with h = 1.3 dx the discrete sums approximate the continuous
    # moments: sum W V = 1 and sum (x_j - x_i) (x) grad_i W V = identity, to the
    # kernel's lattice error (a few per cent for h/dx = 1.3); odd moments vanish
    # by symmetry to round-off.
    dx, h = 1.0, 1.3
    rij = lattice_offsets(dim, dx, 2.0 * h)  # x_i - x_j for particle i at the origin
    w, g = evaluate(kind, dim, h, rij)
    vol = dx**dim
    assert abs(w.sum() * vol - 1.0) < 0.03
    assert np.abs((rij * w[:, None]).sum(axis=0)).max() < 1e-5
    assert np.abs(g.sum(axis=0) * vol).max() < 1e-5
    moment = (-rij)[:, :, None] * g[:, None, :] * vol  # (x_j - x_i)_a (grad_i W)_b
    assert np.allclose(moment.sum(axis=0), np.eye(dim), atol=0.03)


@pytest.mark.parametrize("kind", ["cubic", "wendland"])
def test_gradient_matches_finite_difference(kind: str) -> None:
    rng = np.random.default_rng(1)
    r = rng.uniform(-2.2, 2.2, size=(200, 2))
    eps = 1e-3
    w, g = evaluate(kind, 2, 1.0, r)
    for a in range(2):
        e = np.zeros(2)
        e[a] = eps
        wp, _ = evaluate(kind, 2, 1.0, r + e)
        wm, _ = evaluate(kind, 2, 1.0, r - e)
        fd = (wp - wm) / (2 * eps)
        assert np.allclose(g[:, a], fd, atol=2e-3)
    assert np.all(w[np.linalg.norm(r, axis=1) >= 2.0] == 0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_wendland_against_its_closed_form(dim: int) -> None:
    """Wendland C2 (Dehnen & Aly 2012, table 1, at support 2h): W = sigma_d / h^d
    (1 - q/2)^4 (1 + 2q) and dW/dr = -5 sigma_d / h^(d+1) q (1 - q/2)^3, with sigma_2 =
    7 / (4 pi), sigma_3 = 21 / (16 pi); the gradient is dW/dr along r_ij / r."""
    h = 0.7
    rng = np.random.default_rng(5)
    r = rng.uniform(-1.6, 1.6, size=(300, dim))
    w, g = evaluate("wendland", dim, h, r)
    d = np.linalg.norm(r, axis=1)
    q = d / h
    sigma = {2: 7.0 / (4.0 * np.pi), 3: 21.0 / (16.0 * np.pi)}[dim]
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    want_w = sigma / h**dim * t**4 * (1.0 + 2.0 * q)
    want_dw = -5.0 * sigma / h ** (dim + 1) * q * t**3
    scale = sigma / h**dim  # W(0)
    assert np.allclose(w, want_w, rtol=1e-5, atol=1e-6 * scale)
    assert np.allclose(g, want_dw[:, None] * r / d[:, None], rtol=1e-4, atol=1e-6 * scale / h)
