"""The health checks, each firing with its own message; the adaptive time step; a
run stopped by SIGTERM."""

import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import ROOT, SCENES, preset

from snake_taichi.config import derive
from snake_taichi.config.derived import VISCOUS_DT
from snake_taichi.errors import SimulationError
from snake_taichi.physics.diagnostics import StepStats, check_health
from snake_taichi.physics.model import Simulation

HEALTHY = StepStats(1.0, 10.0, 0.01, 0, 0, 0.01, 1.01)


@pytest.mark.parametrize(
    ("change", "dt", "check", "hint"),
    [
        ({"non_finite": 3}, 1e-4, "NaN or inf in 3 particles", "time.cfl"),
        ({"max_speed": math.inf}, 1e-4, "NaN or inf", "sph.sound_speed"),
        ({"escaped": 2}, 1e-4, "2 fluid particles left the domain", "wall layers"),
        ({"max_density_ratio": 1.7}, 1e-4, "density ratio rho/rho0 reached 1.7", "raise c0"),
        ({}, 1e-12, "time step collapsed to 1e-12 s", "spring stiffness"),
        ({"max_stretch": 0.6}, 1e-4, "a metaball link stretched by 60%", "stiffness"),
    ],
)
def test_each_health_check_fires_with_its_cause(change, dt, check, hint) -> None:
    scene = preset("sea_snake")
    der = derive(scene)
    check_health(HEALTHY, 7, 0.5, 1e-4, scene, der, 0.5)  # healthy: no error
    stats = StepStats(**{**HEALTHY.__dict__, **change})
    with pytest.raises(SimulationError) as err:
        check_health(stats, 7, 0.5, dt, scene, der, 0.5)
    message = str(err.value)
    assert message.startswith("step 7, t = 0.5 s: ") and check in message and hint in message
    assert err.value.step == 7 and err.value.t == 0.5


@pytest.mark.parametrize(
    ("name", "overrides", "check"),
    [
        ("sea_snake", {"run__max_density_ratio": 1.0001}, "density ratio"),
        ("sea_snake", {"time__dt_min": 1.0}, "time step collapsed"),
        (  # in vacuum, neighbours swing in opposition with slack springs: 2A = 1.3 links apart
            "metaballs_vacuum",
            {
                "bodies__0__stiffness": 1e-3,
                "bodies__0__damping": 1e-3,
                "bodies__0__gait__amplitude": 0.3,
                "bodies__0__gait__phase_lag": math.pi,
            },
            "link stretched",
        ),
    ],
)
def test_health_checks_stop_real_runs(name, overrides, check) -> None:
    sim = Simulation(preset(name, **overrides))
    with pytest.raises(SimulationError, match=check):
        for _ in range(400):
            sim.step()
            sim.check()


def test_next_dt_is_the_smallest_of_its_bounds() -> None:
    """dt = min(CFL h / (c0 + v_max), 0.125 h^2 / nu, CFL sqrt(h / a_max), springs)
    (Monaghan 1992; Morris et al. 1997, eq. 36)."""
    sim = Simulation(preset("sea_snake", sph__viscosity=1.0))
    for _ in range(3):
        sim.step()
    s, der, cfl = sim.stats, sim.der, sim.scene.time.cfl
    bounds = {
        "acoustic": cfl * der.h / (der.c0 + s.max_speed),
        "viscous": VISCOUS_DT * der.h**2 / der.nu,
        "force": cfl * math.sqrt(der.h / s.max_accel),
        "springs": sim.bodies.dt_limit(),
    }
    assert sim.next_dt() == min(bounds.values())
    assert (
        min(bounds, key=bounds.get) == "viscous"
    )  # nu = 1 m^2/s: 0.125 h^2 / nu = 2.1 ms < 6.5 ms
    fixed = Simulation(preset("fluid_box", time__dt=1.234e-3))
    assert fixed.next_dt() == 1.234e-3


def test_sigterm_closes_the_run_with_status_143(tmp_path) -> None:
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "snake_taichi", "run", str(SCENES / "sea_snake.toml")]
    cmd += ["--no-render", "--duration", "1000", "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    # wait for a file condition, however long the machine takes: ten diagnostics rows
    diag = out / "diagnostics.csv"
    while not (diag.exists() and diag.read_text().count("\n") > 10):
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 143, err.decode()
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "interrupted" and run["sim_time"] < 1000
    assert (out / "checkpoint.npz").exists()
    assert "resume with" in err.decode()
