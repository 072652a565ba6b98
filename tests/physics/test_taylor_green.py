"""The fluid's viscosity against analytic oracles: the Taylor-Green vortex
(:mod:`snake_taichi.run.taylor_green`), whose amplitude decays as exp(-2 nu k^2 t), its
rate the SPH fluid's effective viscosity, nu plus the artificial viscosity's
alpha h c0 / 8 (Monaghan 2005, in 2D); and plane Poiseuille flow between particle
walls with the transport velocity."""

import math

import numpy as np
from conftest import periodic_box, scene_from

from snake_taichi.config.derived import derive
from snake_taichi.physics.model import Simulation
from snake_taichi.run import taylor_green as tg
from snake_taichi.setup.kinds import FLUID

N, U0, C0, ALPHA, NU = 40, 0.6, 6.0, 0.02, 4e-3  # Re = U0 L / nu = 150, Ma 0.1
K = 2.0 * math.pi  # one vortex pair across the 1 m box


def test_a_taylor_green_vortex_decays_at_the_effective_viscosity() -> None:
    """With the transport velocity, the fitted viscosity is nu + alpha h c0 / 8 within
    12%: the residual is the kernel's smoothing of the mode (k h = 0.2, a second-order
    error of a few percent) and the artificial viscosity's continuum estimate. Without
    it the particles' disorder adds its own dissipation: 1.35 times here, 2.1 times at
    the eel's c0 = 15.4 m/s and dx = 0.02 m (docs/physics.md, "The fluid's viscosity")."""
    dx = 1.0 / N
    overrides = {"sph__sound_speed": C0, "sph__alpha": ALPHA, "sph__viscosity": NU}
    scene = periodic_box(
        N, dx, **overrides, sph__background_pressure=100.0, sph__transport_velocity=True
    )
    sim = Simulation(scene)
    tg.settle(sim, 1.0, 0.1 * dx, 0.3)
    t, a = tg.decay(sim, U0, K, 1.5)
    late = t > 0.3
    nu_fit = tg.fitted_viscosity(t[late], a[late], K)
    nu_eff = derive(scene).nu_eff  # nu + alpha h c0 / 8
    assert abs(nu_fit / nu_eff - 1.0) < 0.12, (nu_fit, nu_eff)


def test_the_transport_velocity_restarts_bit_for_bit() -> None:
    """The drift after a restart takes the saved transport acceleration, not the one
    the fields hold by then: a rerun from a saved state repeats the run exactly."""
    dx = 1.0 / 16
    sim = Simulation(periodic_box(16, dx, sph__transport_velocity=True))
    tg.settle(sim, 1.0, 0.1 * dx, 0.05)  # disordered: the transport acceleration is not 0
    tg.decay(sim, 1.0, K, 0.02)
    saved = sim.get_state()
    assert np.abs(saved["ps_transport_a"]).max() > 0.0
    runs = []
    for _ in range(2):
        sim.set_state(saved)
        sim.advance(0.05)
        runs.append((sim.positions(), sim.velocities()))
    for a, b in zip(runs[0], runs[1], strict=True):
        assert np.array_equal(a, b)


def test_poiseuille_flow_between_particle_walls_with_the_transport_velocity() -> None:
    """Between no-slip particle walls H apart, a body force g drives u = g y (H - y) /
    (2 nu) (steady after ~10 H^2 / (pi^2 nu)). The transport velocity's sum runs over
    the walls' layers as over the fluid; the profile stays within 1% of the centre's
    speed: 0.66% at most measured, 0.3% rms, as without it."""
    height, dx, g, nu = 0.5, 0.025, 0.1, 0.05
    walls = {"x_min": "periodic", "x_max": "periodic", "y_min": "particles", "y_max": "particles"}
    data = {
        "domain": {"lower": [0.0, 0.0], "upper": [0.5, height], "walls": walls},
        "fluid": {"spacing": dx},
        "sph": {
            "sound_speed": 1.0,
            "alpha": 0.0,
            "viscosity": nu,
            "gravity": [g, 0.0],
            "background_pressure": 10.0,
            "transport_velocity": True,
        },
        "render": {"enabled": False},
    }
    sim = Simulation(scene_from(data))
    sim.advance(4.0)
    sim.check()
    fluid = sim.kinds() == FLUID
    y, u = sim.positions()[fluid, 1], sim.velocities()[fluid, 0]
    centre = g * height**2 / (8.0 * nu)
    exact = g / (2.0 * nu) * y * (height - y)
    assert np.abs(u - exact).max() < 0.01 * centre, np.abs(u - exact).max() / centre
