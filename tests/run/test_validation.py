"""Validation against data: hydrostatic pressure, Martin & Moyce's dam break, wall slip."""

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, assert_same_particles, preset, scene_from

from snake_taichi.data import martin_moyce, read_reference
from snake_taichi.physics.model import Simulation
from snake_taichi.physics.particles import FLUID, WALL
from snake_taichi.run.validation import DamBreakProbe, front_error, hydrostatic_profile


def test_shipped_reference_data_is_martin_and_moyce_table_2() -> None:
    """The package's own copy (no ../shared needed): Table 2, n^2 = 2, 16 gauge marks
    0.5 in apart from Z = 1.22 (steps of 0.5 / 2.25 = 0.222), with their passage times T; and, where
    ../shared is beside the checkout, the same numbers as its copy."""
    ref = martin_moyce()
    assert ref.shape == (16, 2)
    assert ref[0].tolist() == [0.0, 1.0] and ref[-1].tolist() == [3.33, 4.11]
    assert np.all(np.diff(ref[:, 0]) > 0)
    assert np.allclose(np.diff(ref[2:, 1]), 0.5 / 2.25, atol=0.01)  # Z to 2 decimals
    shared = ROOT.parent / "shared" / "reference-data" / "martin_moyce_1952_surge_front.csv"
    if shared.exists():
        assert np.array_equal(read_reference(shared.read_text().splitlines()), ref)


def test_hydrostatic_tank() -> None:
    scene = preset("hydrostatic_tank")
    sim = Simulation(scene)
    kind = sim.kinds()
    walls0 = sim.positions()[kind == WALL]
    mass0, masses0 = sim.totals()["mass"], sim.masses()
    energy, vmax = [sim.totals()["kinetic_energy"]], 0.0
    while sim.t < scene.run.duration:
        sim.step()
        sim.check()
        vmax = max(vmax, sim.stats.max_speed)
        if sim.steps % 50 == 0:
            energy.append((sim.t, sim.totals()["kinetic_energy"]))
    x, p = sim.positions(), sim.pressures()
    fl = x[kind == FLUID]
    # no particle crossed a wall (a wall face is at x = 0, x = 0.4 and y = 0)
    assert fl[:, 0].min() > 0.0 and fl[:, 0].max() < 0.4 and fl[:, 1].min() > 0.0
    assert np.array_equal(sim.positions()[kind == WALL], walls0)  # walls never move
    assert_same_particles(sim, kind, masses0)
    # Kinetic energy decays towards zero: the start-up transient (the lattice is a few
    # per cent out of discrete balance) dies out within 0.5 s, and what WCSPH keeps
    # afterwards are spurious currents well under 2% of the wave speed sqrt(g H).
    # After ~0.6 s the square lattice slips along the diagonal from the bottom corners
    # (a square lattice under pressure is not the particles' stable arrangement) and
    # the currents saturate at KE = 0.92e-6 to 1.02e-6 M g H, depending on rounding
    # alone (neighbour order, list skin 0 / 0.1 / 0.2): v_rms ~ 0.14% of sqrt(g H).
    # 2e-6 M g H (v_rms < 0.2% of sqrt(g H)) bounds that; a wrong wall force or
    # an unstable step gives orders of magnitude more.
    t = np.asarray([e[0] for e in energy[1:]])
    ke = np.asarray([e[1] for e in energy[1:]])
    assert ke[(t > 0.4) & (t < 0.5)].max() < 0.5 * ke[t < 0.1].max()
    mgh = mass0 * 9.81 * 0.4
    assert ke.max() < 2e-6 * mgh
    assert vmax < 0.02 * math.sqrt(9.81 * 0.4)
    prof = hydrostatic_profile(scene, x, p, kind, sim.der.rho0)
    interior = prof[(prof[:, 1] > 3 * scene.fluid.spacing)]  # below the kernel-truncated top rows
    p_scale = sim.der.rho0 * 9.81 * 0.4
    err = np.abs(interior[:, 2] - interior[:, 3]) / p_scale
    # Tolerance: WCSPH at rest carries acoustic noise of order rho0 c0 |v| and the
    # delta-SPH/Adami discretisation error of order (dx/H)^2 ~ 1e-3; 3% of rho0 g H
    # bounds the row-averaged error with margin, 10% would mean a wrong wall pressure.
    assert err.mean() < 0.03 and err.max() < 0.06


def run_dam_break(resolution: int, t_end: float, tmp_path: Path) -> Path:
    a = 0.05715
    scene = preset("dam_break", fluid__spacing=a / resolution, run__duration=t_end)
    sim = Simulation(scene)
    probe = DamBreakProbe(scene, tmp_path, append=False)
    next_out = 0.0
    while sim.t < t_end:
        if sim.t >= next_out - 1e-12:
            probe.sample(sim.t, sim.positions(), sim.kinds())
            next_out += scene.run.output_interval
        sim.step()
        sim.check()
    probe.close()
    return tmp_path / "dam_break.csv"


def test_dam_break_front_follows_martin_moyce(tmp_path) -> None:
    g, a = 9.81, 0.05715
    csv = run_dam_break(12, 2.6 / math.sqrt(2 * g / a), tmp_path)
    err = front_error(csv, t_max=2.5)
    # Band: the experiment lags any inviscid model early on (the gate's opening and the
    # wet floor delay the release by about dT = 0.2-0.4 in Martin & Moyce's own
    # discussion), so SPH leads by up to ~0.4 in Z around T = 1-2.5; at a/dx = 12 the
    # front is resolved to dx/a = 0.08 and the tip thins to a single particle row,
    # which a 3 dx floor window catches a little late or early: +-0.15. Hence
    # -0.25 <= Z_SPH - Z_exp <= +0.6, and the mean lead must be positive but < 0.4.
    from snake_taichi.data import read_csv

    d = read_csv(csv)
    ref = martin_moyce()
    ref = ref[(ref[:, 0] > 0) & (ref[:, 0] <= 2.5)]
    dz = np.interp(ref[:, 0], d["T"], d["Z"]) - ref[:, 1]
    assert err["points"] >= 9
    assert dz.min() >= -0.25 and dz.max() <= 0.6, dz
    assert 0.0 < err["mean_dZ"] < 0.4


@pytest.mark.parametrize("slip", ["no_slip", "free_slip"])
def test_wall_slip(slip: str) -> None:
    """Fluid moving at U along a wall (periodic in x), from rest relative to it.

    No slip: Stokes' first problem, u(y, t) = U erf(y / (2 sqrt(nu t))) with nu the
    physical plus the artificial viscosity. The profile's slope at the wall is
    U / sqrt(pi nu t), so a wall surface misplaced by dx/8 (or a viscosity 20% off)
    moves the rows near it by ~0.03 U: each of the first ten rows' mean must lie
    within 0.03 U of the erf. Free slip: the wall exerts no shear, and a uniform
    flow feels none from the fluid either, so every row keeps U.
    """
    u, dx = 0.5, 0.01
    data = {
        "domain": {
            "lower": [0.0, 0.0],
            "upper": [0.4, 0.3],
            "walls": {
                "x_min": "periodic",
                "x_max": "periodic",
                "y_min": "particles",
                "y_max": "reflect",
                "slip": slip,
            },
        },
        "fluid": {"spacing": dx},
        "sph": {"reference_speed": 1.0, "alpha": 0.02, "viscosity": 5e-3},
        "render": {"enabled": False},
    }
    sim = Simulation(scene_from(data))
    v = sim.velocities()
    v[:, 0] = np.where(sim.kinds() == FLUID, u, 0.0)
    sim.ps.v.from_numpy(v[sim.ps.pid.to_numpy()].astype(np.float32))
    sim._refresh(0.0)
    sim.advance(0.1)
    sim.check()
    x, v, k = sim.positions(), sim.velocities(), sim.kinds()
    diffusion = 2.0 * math.sqrt(sim.der.nu_eff * sim.t)  # 2 sqrt(nu t) = 4.6 dx
    for row in range(10):
        sel = (k == FLUID) & (x[:, 1] >= row * dx) & (x[:, 1] < (row + 1) * dx)
        y, ratio = x[sel, 1].mean(), v[sel, 0].mean() / u
        want = math.erf(y / diffusion) if slip == "no_slip" else 1.0
        assert abs(ratio - want) < 0.03, (row, ratio, want)
    assert np.all(sim.velocities()[k == WALL] == 0.0)
