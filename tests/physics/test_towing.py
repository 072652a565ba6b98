"""Towed bodies: the prescribed motion, momentum balance with the fluid, the drag
coefficient's definition, and the bad input a towed body can have."""

import dataclasses
import json
import math

import numpy as np
import pytest
from conftest import SCENES, scene_from, towed_disc, towing_impulse

from snake_taichi.apps.cli import main
from snake_taichi.config import derive
from snake_taichi.physics.model import Simulation
from snake_taichi.run.swim import THRUST_COLUMNS, thrust_row, towing_summary
from snake_taichi.setup.chain import make_chain


def test_towed_disc_follows_its_prescribed_motion() -> None:
    """X(t) = X0 + U t + A sin(2 pi f t) e_U exactly (f32), whatever the forces."""
    sim = Simulation(towed_disc(fluid=True, amplitude=0.02, frequency=2.0))
    x0 = sim.metaballs()["X"][0].copy()
    for _ in range(60):
        sim.step()
        sim.check()
        t, w = sim.t, 2 * math.pi * 2.0
        mb = sim.metaballs()
        want_x = x0 + np.array([0.2 * t + 0.02 * math.sin(w * t), 0.0])
        want_v = np.array([0.2 + 0.02 * w * math.cos(w * t), 0.0])
        assert np.allclose(mb["X"][0], want_x, atol=2e-6)
        assert np.allclose(mb["V"][0], want_v, atol=2e-6)
    assert np.abs(mb["Ff"][0]).max() > 0.0  # the fluid pushes back; the disc ignores it


@pytest.mark.parametrize("body_pressure", ["mirrored", "extrapolated"])
def test_towing_momentum_balances_the_fluids(body_pressure: str) -> None:
    """In a periodic box the fluid's momentum grows by exactly the impulse the towed
    disc gives it: dP/dt = -F_fluid-on-body, integrated as the kicks do (each force
    evaluation weighs (dt_before + dt_after) / 2), to f32 round-off, whichever pressure
    the boundary shows the fluid."""
    sim = Simulation(towed_disc(fluid=True, body_pressure=body_pressure))
    gained, impulse, scale = towing_impulse(sim, 150)
    assert np.abs(impulse).max() > 10 * 1e-4 * scale  # the disc does push the fluid
    assert np.allclose(gained, impulse, atol=1e-4 * scale)


def test_drag_coefficient_of_a_known_force() -> None:
    """C_D = <-F . e_U> / (rho0 U^2 D / 2) over the last third; C_L from the normal."""
    scene = towed_disc(fluid=True)
    der = derive(scene)
    chain = make_chain(scene.bodies[0], der.mass)
    t = np.linspace(0.0, 3.0, 301)
    q = 0.5 * 1000.0 * 0.2**2 * 0.12
    thrust = {"t": t, "fx": np.where(t < 1.0, -9.0, -2.5 * q), "fy": 0.3 * q * np.sin(40 * t)}
    s = towing_summary(thrust, chain, der)
    assert s["drag_coefficient"] == pytest.approx(2.5, rel=1e-12)  # the start is left out
    assert s["lift_coefficient_rms"] == pytest.approx(0.3 / math.sqrt(2), rel=0.02)
    assert s["reynolds"] == pytest.approx(0.2 * 0.12 / 1e-3, rel=1e-12)
    assert s["reynolds_effective"] < s["reynolds"]  # the artificial viscosity adds to nu


def test_towed_cylinder_preset_reports_its_coefficients(tmp_path) -> None:
    out = tmp_path / "run"
    args = ["run", "towed_cylinder", "--no-render", "--duration", "1.0", "--out", str(out)]
    assert main([*args, "--set", "fluid.spacing=0.025"]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["reynolds"] == pytest.approx(20.0, rel=1e-9)  # U D / nu = 0.1 0.1 / 5e-4
    assert run["reynolds_effective"] == pytest.approx(0.1 * 0.1 / run["nu_eff"], rel=1e-9)
    assert run["drag_coefficient"] > 0.5 and "mean_speed" not in run  # resists; not a swimmer


@pytest.mark.parametrize(
    ("sets", "key", "allowed"),
    [
        (["bodies.0.gait.amplitude=0.05"], "bodies.0.gait", "gait.amplitude = 0"),
        (["bodies.0.motion=free"], "bodies.0.motion", "no tow keys"),
        (["bodies.0.tow_amplitude=0.01"], "bodies.0.tow_frequency", "both > 0"),
        (["bodies.0.tow_velocity=[0.1]"], "bodies.0.tow_velocity", "numbers"),
    ],
)
def test_bad_towing_input_is_one_line_exit_2(capsys, tmp_path, sets, key, allowed) -> None:
    args = ["run", str(SCENES / "towed_cylinder.toml"), "--no-render"]
    args += [a for s in sets for a in ("--set", s)] + ["--out", str(tmp_path / "r")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and allowed in err[0]
    assert not (tmp_path / "r").exists()


def test_a_ramped_tow_starts_smoothly() -> None:
    """With tow_ramp T the speed grows as U sin^2(pi t / 2T): X0 + U (t/2 - T sin(pi
    t/T) / 2 pi) before T and X0 + U (t - T/2) after, at rest at t = 0."""
    scene = towed_disc(fluid=False)
    ramp = 0.05
    sim = Simulation(dataclasses.replace(scene, bodies=(replace_body(scene, tow_ramp=ramp),)))
    x0 = sim.metaballs()["X"][0].copy()
    assert np.allclose(sim.metaballs()["V"][0], 0.0)
    seen_before = seen_after = False
    while sim.t < 2 * ramp:
        sim.step()
        t = sim.t
        if t < ramp:
            s, rate = (
                0.5 * t - ramp * math.sin(math.pi * t / ramp) / (2 * math.pi),
                math.sin(0.5 * math.pi * t / ramp) ** 2,
            )
            seen_before = True
        else:
            s, rate = t - 0.5 * ramp, 1.0
            seen_after = True
        mb = sim.metaballs()
        assert np.allclose(mb["X"][0], x0 + np.array([0.2 * s, 0.0]), atol=2e-6)
        assert np.allclose(mb["V"][0], [0.2 * rate, 0.0], atol=2e-6)
    assert seen_before and seen_after


def replace_body(scene, **changes):
    return dataclasses.replace(scene.bodies[0], **changes)


def test_an_inviscid_fluid_pushes_with_pressure_alone() -> None:
    """No viscosity and no artificial viscosity: the fluid force is all pressure. With
    a viscosity the viscous part drags the towed disc back."""
    for nu, alpha in ((0.0, 0.0), (1e-3, 0.0)):
        sph = dataclasses.replace(towed_disc(fluid=True).sph, viscosity=nu, alpha=alpha)
        sim = Simulation(dataclasses.replace(towed_disc(fluid=True), sph=sph))
        for _ in range(20):
            sim.step()
        sim.check()
        mb = sim.metaballs(parts=True)
        viscous = mb["Ff"][0] - mb["Ff_p"][0]
        if nu == 0.0:  # zero to the round-off of fast-math sums
            assert np.abs(viscous).max() < 1e-6 * np.abs(mb["Ff_p"][0]).max()
        else:
            assert viscous[0] < 0.0  # towed along +x through fluid at rest


def _held_disc_lift(dx: float, r: float) -> tuple[float, float]:
    """Mean lift on a disc of radius r held in the middle of a tank of still water
    over t = 0.3 to 0.6 s, after the cut lattice has settled, and the largest viscous
    part of the fluid force seen (N/m)."""
    walls = {"x_min": "particles", "x_max": "particles", "y_min": "particles"}
    data = {
        "domain": {
            "lower": [0.0, 0.0],
            "upper": [0.8, 0.8],
            "walls": walls | {"y_max": "reflect", "layers": 3},
        },
        "fluid": {"spacing": dx},
        "sph": {
            "density": "continuity",
            "reference_speed": 1.0,
            "alpha": 0.1,
            "viscosity": 1e-3,
            "gravity": [0.0, -9.81],
        },
        "bodies": [
            {
                "count": 1,
                "radius": [r],
                "mass": 10.0,
                "head": [0.4, 0.4],
                "motion": "towed",
                "tow_velocity": [0.0, 0.0],
                "gait": {"amplitude": 0.0},
            }
        ],
        "render": {"enabled": False},
    }
    sim = Simulation(scene_from(data))
    lift, viscous = [], 0.0
    while sim.t < 0.6:
        sim.step()
        if sim.steps % 4:  # the forces every 4th step (~1.6 ms; the sloshing's period
            continue  # is ~0.1 s): each reading costs more than a step
        mb = sim.metaballs(parts=True)
        viscous = max(viscous, float(np.abs(mb["Ff"][0] - mb["Ff_p"][0]).max()))
        if sim.t > 0.3:
            lift.append(mb["Ff_p"][0][1])
    sim.check()
    return float(np.mean(lift)), viscous


def test_a_disc_held_in_still_water_feels_archimedes() -> None:
    """A disc held in a tank of still water: the pressure part of the fluid force is
    the buoyancy rho0 g pi R^2 up, and the viscous part is small (the water sloshes a
    little as the cut lattice settles). The body feels the pressure mirrored from the
    fluid particles around it, at a kernel-weighted distance delta ~ dx off its rim,
    where it is rho0 g delta lower above and higher below: over the circle that adds
    rho0 g delta pi R, so the lift is high by about delta / R, first order in dx
    (measured 0.87 dx/R at R/dx = 5, 0.90 at 8, 0.78 at 10)."""
    r = 0.1
    buoyancy = 1000.0 * 9.81 * math.pi * r * r
    spacings = (0.02, 0.0125)
    errors = []
    for dx in spacings:
        lift, viscous = _held_disc_lift(dx, r)
        errors.append(lift / buoyancy - 1.0)
        assert 0.0 < errors[-1] < 1.2 * dx / r
        assert viscous < 0.05 * buoyancy
    # it converges at first order: the error scales with dx, to 15%
    assert errors[1] / errors[0] < 1.15 * spacings[1] / spacings[0]


def test_thrust_row_splits_the_force_and_takes_the_moment_about_the_centre() -> None:
    mb = {
        "M": np.array([1.0, 3.0]),
        "X": np.array([[0.0, 0.0], [1.0, 0.0]]),
        "V": np.zeros((2, 2)),
        "Ff": np.array([[0.0, 2.0], [1.0, -1.0]]),
        "Ff_p": np.array([[0.0, 1.5], [0.5, -1.0]]),
        "tau": np.array([0.25, 0.0]),
        "Fa": np.zeros((2, 2)),
    }
    row = dict(zip(THRUST_COLUMNS, thrust_row(1.0, mb, slice(0, 2)), strict=True))
    assert (row["fx"], row["fy"]) == (1.0, 1.0)
    assert (row["fx_pressure"], row["fy_pressure"]) == (0.5, 0.5)
    assert (row["fx_viscous"], row["fy_viscous"]) == (0.5, 0.5)
    # centre of mass at x = 0.75: arms -0.75 and +0.25 along x
    assert row["mz"] == pytest.approx(-0.75 * 2.0 + 0.25 * -1.0 + 0.25)


def test_a_prescribed_midlines_power_is_the_work_it_does_on_the_fluid() -> None:
    """No actuation force moves a prescribed midline: its power is -sum Ff . V + tau omega,
    the rate of work against the fluid's force and torque; a free chain's stays Fa . V."""
    mb = {
        "M": np.array([1.0, 1.0]),
        "X": np.array([[0.0, 0.0], [1.0, 0.0]]),
        "V": np.array([[0.5, 1.0], [0.0, -2.0]]),
        "Ff": np.array([[-2.0, -1.0], [4.0, 3.0]]),
        "Ff_p": np.zeros((2, 2)),
        "tau": np.array([0.5, -1.0]),
        "omega": np.array([2.0, 3.0]),
        "Fa": np.array([[1.0, 0.0], [0.0, 1.0]]),
    }
    free = dict(zip(THRUST_COLUMNS, thrust_row(0.0, mb, slice(0, 2)), strict=True))
    assert free["power"] == pytest.approx(0.5 - 2.0)
    held = dict(zip(THRUST_COLUMNS, thrust_row(0.0, mb, slice(0, 2), True), strict=True))
    # Ff . V = -1 - 1 + 0 - 6 = -8, tau . omega = 1 - 3 = -2
    assert held["power"] == pytest.approx(0.5 - 2.0 + 8.0 + 2.0)


def test_a_saved_state_carries_the_rims_last_velocity() -> None:
    # The extrapolated body pressure takes a boundary particle's acceleration from its
    # velocity at the last force stage (FluidModel.rim_v), which the state saves: a
    # disc towed with a heave, restored mid-way, steps on bit for bit; restored without
    # those velocities (they stay those of a later step) its first step's rim
    # pressures differ.
    sim = Simulation(towed_disc(True, 0.02, 2.0, body_pressure="extrapolated"))
    for _ in range(20):
        sim.step()
    saved = sim.get_state()
    assert "ps_rim_v" in saved
    for _ in range(5):
        sim.step()
    want = sim.get_state()["ps_p"]
    for state in (saved, {k: a for k, a in saved.items() if k != "ps_rim_v"}):
        sim.set_state(state)
        for _ in range(5):
            sim.step()
        got = sim.get_state()["ps_p"]
        assert np.array_equal(got, want) == (state is saved)
