"""Metaball chains: the gait in vacuum, momentum, buoyancy, swimming, no overlap."""

import math

import numpy as np
import pytest
from conftest import preset, scene_from

from snake_taichi.particles import FLUID
from snake_taichi.simulation import Simulation


def test_vacuum_gait_is_the_papers_oscillation() -> None:
    scene = preset("metaballs_vacuum")
    body = scene.bodies[0]
    f, lag, amp = body.gait.frequency, body.gait.phase_lag, body.gait.amplitude
    sim = Simulation(scene)
    ts, ys, xs = [], [], []
    while sim.t < 10.0 / f:
        sim.step()
        sim.check()
        mb = sim.metaballs()
        ts.append(sim.t)
        ys.append(mb["X"][:, 1])
        xs.append(np.average(mb["X"][:, 0], weights=mb["M"]))
    t, y, x = np.asarray(ts), np.asarray(ys), np.asarray(xs)
    length = (body.count - 1) * body.spacing + 2 * body.radius[0]
    # no longitudinal force: the centre of mass stays put along the axis
    assert np.abs(x - x[0]).max() < 0.01 * length
    # The fixed-direction gait is unstable in yaw (docs/physics.md, growth rate
    # sqrt(n A^2 M w^2 / 2 I) ~ 0.56/s here), so the sinusoid is checked over the
    # first three cycles, where the yaw is still below 1% of A per metaball.
    w = 2 * math.pi * f
    early = t <= 3.0 / f
    te = t[early]
    basis = np.stack([np.sin(w * te), np.cos(w * te), np.ones_like(te)], axis=1)
    phases = []
    for i in range(body.count):
        coef, *_ = np.linalg.lstsq(basis, y[early, i], rcond=None)
        fit = basis @ coef
        # a sinusoid at f: the fit leaves under 3% of the amplitude (springs' jitter)
        assert np.abs(y[early, i] - fit).max() < 0.03 * amp
        assert math.hypot(coef[0], coef[1]) == pytest.approx(amp, rel=0.03)
        assert coef[2] == pytest.approx(body.head[1], abs=0.03 * amp)
        phases.append(math.atan2(coef[1], coef[0]))
    # theta_i = -i * phase_lag: each metaball lags its head-side neighbour
    for i in range(1, body.count):
        d = (phases[i] - phases[i - 1] + math.pi) % (2 * math.pi) - math.pi
        assert d == pytest.approx(-lag, abs=0.02)


def test_vacuum_gait_envelope_grows_towards_the_tail() -> None:
    # head_amplitude = r: A_i = A (r + (1 - r) i / (n - 1)); in vacuum each metaball
    # follows its own A_i (the springs couple the lateral motion only at second
    # order, (A / spacing)^2 ~ 3%)
    scene = preset("metaballs_vacuum", bodies__0__gait__head_amplitude=0.25)
    body = scene.bodies[0]
    f, amp, n = body.gait.frequency, body.gait.amplitude, body.count
    sim = Simulation(scene)
    ts, ys = [], []
    while sim.t < 2.0 / f:
        sim.step()
        sim.check()
        ts.append(sim.t)
        ys.append(sim.metaballs()["X"][:, 1])
    t, y = np.asarray(ts), np.asarray(ys)
    w = 2 * math.pi * f
    basis = np.stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)], axis=1)
    for i in range(n):
        coef, *_ = np.linalg.lstsq(basis, y[:, i], rcond=None)
        want = amp * (0.25 + 0.75 * i / (n - 1))
        assert math.hypot(coef[0], coef[1]) == pytest.approx(want, rel=0.05, abs=0.01 * amp)


def free_body_box(amplitude: float, internal: bool, coupling: str = "boundary"):
    data = {
        "domain": {
            "lower": [0.0, 0.0],
            "upper": [1.5, 1.0],
            "walls": {w: "periodic" for w in ("x_min", "x_max", "y_min", "y_max")},
        },
        "fluid": {"spacing": 0.05},
        "sph": {"reference_speed": 0.5, "alpha": 0.05},
        "bodies": [
            {
                "count": 3,
                "radius": [0.1],
                "mass_ratio": 20.0,
                "head": [1.0, 0.5],
                "spacing": 0.25,
                "coupling": coupling,
                "gait": {"amplitude": amplitude, "frequency": 2.0, "internal": internal},
            }
        ],
        "render": {"enabled": False},
    }
    return scene_from(data)


@pytest.mark.parametrize("coupling", ["boundary", "kernel"])
@pytest.mark.parametrize("amplitude,internal", [(0.0, False), (0.03, True), (0.03, False)])
def test_momentum_of_fluid_plus_body(coupling, amplitude, internal) -> None:
    # Fully periodic, no walls, no gravity: the only external force is the gait when
    # it is not made internal, so P(t) - P(0) = int sum_i F_i dt, which we integrate
    # alongside; with internal actuation or none, P is constant.
    scene = free_body_box(amplitude, internal, coupling)
    sim = Simulation(scene)
    p0 = np.array([sim.totals()["momentum_x"], sim.totals()["momentum_y"]])
    scale = sim.totals()["mass"] * 0.1
    impulse = np.zeros(2)
    for _ in range(150):
        fa_before = sim.metaballs()["Fa"].sum(axis=0)
        dt = sim.step()
        sim.check()
        impulse += 0.5 * dt * (fa_before + sim.metaballs()["Fa"].sum(axis=0))
    p1 = np.array([sim.totals()["momentum_x"], sim.totals()["momentum_y"]])
    expected = impulse if (amplitude > 0 and not internal) else np.zeros(2)
    if amplitude > 0 and not internal:
        assert np.abs(expected).max() > 100 * 1e-4 * scale  # the check can see it
    assert np.abs(p1 - p0 - expected).max() < 1e-4 * scale


def buoyancy_tank(density_ratio: float, coupling: str = "boundary"):
    r, dx = 0.08, 0.02
    data = {
        "domain": {
            "lower": [0.0, 0.0],
            "upper": [0.6, 0.8],
            "walls": {
                "x_min": "particles",
                "x_max": "particles",
                "y_min": "particles",
                "y_max": "particles",
            },
        },
        "fluid": {"spacing": dx},
        "sph": {"gravity": [0.0, -9.81], "reference_speed": 4.0, "alpha": 0.1},
        "bodies": [
            {
                "count": 1,
                "radius": [r],
                "mass": density_ratio * 1000 * math.pi * r * r,
                "head": [0.3, 0.4],
                "coupling": coupling,
                "gait": {"amplitude": 0.0},
            }
        ],
        "render": {"enabled": False},
    }
    return scene_from(data)


@pytest.mark.parametrize("ratio,sign", [(2.0, -1), (0.5, +1)])
def test_buoyancy(ratio: float, sign: int) -> None:
    # Net force (rho_b - rho0) V g and added mass ~rho0 V: |a| ~ g |1 - 1/ratio| / 2
    # ~ 2.5-5 m/s^2, so after 0.2 s the ball has moved ~5 cm, 2.5 spacings.
    sim = Simulation(buoyancy_tank(ratio))
    y0 = sim.metaballs()["X"][0, 1]
    sim.advance(0.2)
    sim.check()
    dy = sim.metaballs()["X"][0, 1] - y0
    assert sign * dy > 0.02


@pytest.mark.parametrize("coupling", ["boundary", "kernel"])
def test_snake_swims_head_first(coupling: str) -> None:
    scene = preset(
        "sea_snake",
        bodies__0__coupling=coupling,
        run__duration=3.0,
        run__settle_cycles=1.0,
        render__enabled=False,
    )
    sim = Simulation(scene)
    x0 = np.average(sim.metaballs()["X"][:, 0], weights=sim.metaballs()["M"])
    radii = sim.metaballs()["R"]
    inside_checks = 0
    while sim.t < 3.0:
        sim.step()
        sim.check()
        if sim.steps % 25 == 0:
            mb = sim.metaballs()
            X = mb["X"]
            d = np.linalg.norm(X[:, None] - X[None], axis=2) + np.eye(len(X)) * 1e9
            assert np.all(d >= radii[:, None] + radii[None, :])  # metaballs never overlap
            if coupling == "boundary":
                fl = sim.positions()[sim.kinds() == FLUID]
                dist = np.linalg.norm(fl[:, None] - X[None], axis=2)
                # No fluid inside a disc: the disc is sampled by boundary rings whose
                # outermost lies dx/4 inside the rim (layout.BOUNDARY_SPACING), so a
                # fluid centre past R - dx/4 has entered the sampled solid. WCSPH walls
                # are soft: fluid may approach to a fraction of dx (seen: 0.09 dx).
                dx = scene.fluid.spacing
                assert np.all(dist >= radii[None, :] - 0.25 * dx)
                inside_checks += 1
    x1 = np.average(sim.metaballs()["X"][:, 0], weights=sim.metaballs()["M"])
    # head first: +x. The paper's metaballs are 80x denser than water, so the speed
    # is small (mm/s); we test its sign against the ~1e-5 m noise of the COM.
    assert x1 - x0 > 1e-3
    assert coupling == "kernel" or inside_checks > 10
