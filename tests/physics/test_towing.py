"""Towed bodies: the prescribed motion, momentum balance with the fluid, the drag
coefficient's definition, and the bad input a towed body can have."""

import json
import math

import numpy as np
import pytest
from conftest import SCENES, towed_disc

from snake_taichi.apps.cli import main
from snake_taichi.config import derive
from snake_taichi.physics.model import Simulation
from snake_taichi.run.swim import towing_summary
from snake_taichi.setup.chain import make_chain
from snake_taichi.setup.kinds import FLUID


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


def test_towing_momentum_balances_the_fluids() -> None:
    """In a periodic box the fluid's momentum grows by exactly the impulse the towed
    disc gives it: dP/dt = -F_fluid-on-body, integrated as the kicks do (each force
    evaluation weighs (dt_before + dt_after) / 2), to f32 round-off."""
    sim = Simulation(towed_disc(fluid=True))
    fluid = sim.kinds() == FLUID

    def fluid_momentum() -> np.ndarray:
        return (sim.masses()[fluid, None] * sim.velocities()[fluid].astype(np.float64)).sum(0)

    p0 = fluid_momentum()
    forces, dts = [sim.metaballs()["Ff"][0]], []
    for _ in range(150):
        sim.step()
        sim.check()
        forces.append(sim.metaballs()["Ff"][0])
        dts.append(sim.dt)
    f, dt = np.asarray(forces), np.asarray(dts)
    impulse = -(0.5 * (f[:-1] + f[1:]) * dt[:, None]).sum(axis=0)
    gained = fluid_momentum() - p0
    scale = np.abs(f).sum(axis=0).max() * dt.mean()  # sum |F| dt: the round-off's scale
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
