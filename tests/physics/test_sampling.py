"""Sampling the fluid at points (probes): Shepard-normalised SPH interpolation."""

import numpy as np
from conftest import periodic_box, preset

from snake_taichi.physics.model import Simulation
from snake_taichi.setup.kinds import FLUID


def _with_velocity(sim: Simulation, velocity) -> None:
    """Give every fluid particle the velocity velocity(x) (an (N, 2) function)."""
    state = sim.get_state()
    x, kind = state["ps_x"], state["ps_kind"]
    v = state["ps_v"]
    fluid = kind == FLUID
    v[fluid] = velocity(x[fluid].astype(np.float64))
    sim.set_state(state)


def test_a_uniform_flow_is_read_exactly_everywhere() -> None:
    """Across the periodic seam, between lattice points and on them: v, rho and p of
    a uniform state to 1% (the Shepard denominator makes constants exact)."""
    sim = Simulation(periodic_box(n=12, dx=0.1))
    _with_velocity(sim, lambda x: np.tile([0.3, -0.2], (len(x), 1)))
    points = np.array([[0.6, 0.6], [0.013, 0.61], [1.19, 0.005], [0.37, 0.84]])
    got = sim.sample(points)
    rho, p = sim.densities(), sim.pressures()
    assert np.allclose(got["v"], [0.3, -0.2], rtol=0.01, atol=0.0)
    assert np.allclose(got["rho"], rho.mean(), rtol=0.01)
    assert np.allclose(got["p"], p.mean(), rtol=0.01, atol=1e-3 * abs(p).max() + 1e-9)
    assert np.all(np.abs(got["weight"] - 1.0) < 0.05)  # the kernel's partition of unity


def test_a_linear_shear_is_read_to_second_order() -> None:
    """v_x = s (y - y_c) inside the box (away from the seam, where it jumps): the
    interpolation's error is O(dx^2) and zero by symmetry on the lattice."""
    sim = Simulation(periodic_box(n=16, dx=0.1))
    shear = 2.0
    _with_velocity(sim, lambda x: np.stack([shear * (x[:, 1] - 0.8), 0 * x[:, 0]], axis=1))
    points = np.array([[0.8, 0.8], [0.55, 0.72], [0.9, 1.03], [1.1, 0.6]])
    got = sim.sample(points)
    want = shear * (points[:, 1] - 0.8)
    assert np.abs(got["v"][:, 0] - want).max() < 0.01 * shear * 0.8  # 1% of the range
    assert np.abs(got["v"][:, 1]).max() < 1e-6


def test_no_fluid_in_reach_gives_nan() -> None:
    sim = Simulation(preset("fluid_box"))  # reflecting walls: no images
    got = sim.sample(np.array([[12.0, 0.5]]))
    assert np.isnan(got["v"]).all() and got["weight"][0] == 0.0
