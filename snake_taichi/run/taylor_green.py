"""The Taylor-Green vortex in a periodic box: an analytic oracle for the viscosity.

u = U sin(kx) cos(ky), v = -U cos(kx) sin(ky) solves the incompressible Navier-Stokes
equations in a periodic box of side 2 pi / k, its amplitude decaying as
exp(-2 nu k^2 t) (Taylor & Green 1937), so the SPH fluid's decay rate is its
effective viscosity (docs/physics.md, "The fluid's viscosity").
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _waves(x: np.ndarray, k: float) -> tuple[np.ndarray, ...]:
    """sin kx, cos kx, sin ky, cos ky."""
    return np.sin(k * x[:, 0]), np.cos(k * x[:, 0]), np.sin(k * x[:, 1]), np.cos(k * x[:, 1])


def velocity(x: np.ndarray, u0: float, k: float) -> np.ndarray:
    """(N, 2) Taylor-Green velocities at positions x (N, 2), m/s."""
    sx, cx, sy, cy = _waves(x, k)
    return np.stack([u0 * sx * cy, -u0 * cx * sy], axis=1)


def amplitude(x: np.ndarray, v: np.ndarray, k: float) -> float:
    """The flow's projection on the mode: U for :func:`velocity` on an even lattice."""
    sx, cx, sy, cy = _waves(x, k)
    return float(2.0 * np.mean(v[:, 0] * sx * cy - v[:, 1] * cx * sy))


def settle(sim: Any, side: float, shake: float, duration: float, seed: int = 1) -> None:
    """Shake the fluid's lattice by up to ``shake`` (m) and let it settle at rest for
    ``duration`` s, the velocities zeroed every 0.05 s: a square lattice sheared by the
    vortex rearranges in one burst, a settled, disordered one does not."""
    state = sim.get_state()
    rng = np.random.default_rng(seed)
    state["ps_x"] = (state["ps_x"] + rng.uniform(-shake, shake, state["ps_x"].shape)) % side
    sim.set_state(state)
    sim.state_changed()  # the lists, for the moved particles
    while sim.t < duration:
        sim.advance(0.05)
        state = sim.get_state()
        state["ps_v"] *= 0.0
        sim.set_state(state)


def decay(sim: Any, u0: float, k: float, duration: float, every: float = 0.05):
    """Start the vortex on ``sim``'s particles and step it for ``duration`` s; returns
    the times since the start and the amplitudes over U, every ``every`` s."""
    state = sim.get_state()
    state["ps_v"] = velocity(state["ps_x"], u0, k).astype(state["ps_v"].dtype)
    sim.set_state(state)
    t0, times, amps = sim.t, [], []
    while sim.t < t0 + duration - 1e-9:
        sim.advance(every)
        sim.check()
        times.append(sim.t - t0)
        amps.append(amplitude(sim.positions(), sim.velocities(), k) / u0)
    return np.asarray(times), np.asarray(amps)


def fitted_viscosity(t: np.ndarray, a: np.ndarray, k: float) -> float:
    """The kinematic viscosity of the exponential fitted to |a(t)|, m^2/s."""
    return float(-np.polyfit(t, np.log(np.abs(a)), 1)[0] / (2.0 * k * k))
