"""Shared fixtures: every test runs on ti.cpu and leaves Taichi reset."""

from __future__ import annotations

import copy
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from snake_taichi.config import apply_override, read_toml, scene_from_dict
from snake_taichi.config.schema import Scene
from snake_taichi.physics import backend
from snake_taichi.physics.particles import BODY
from snake_taichi.setup.kinds import FLUID

# Taichi's advanced IR optimisation off (physics/backend.py): most of a cold suite is
# compiling each scene's kernels, 2.5 to 3 times faster so, while its steps are short;
# set before any test starts a run in a subprocess, which inherits it.
# tests/physics/test_backend.py checks that the "full" kernels give the same flow.
os.environ.setdefault(backend.COMPILE_SWITCH, "fast")

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"


@pytest.fixture(autouse=True)
def _taichi_reset():
    """Free every field after each test (Simulation calls ti.init itself)."""
    yield
    backend.reset()


def scene_from(data: dict, **overrides) -> Scene:
    """A validated Scene from a raw table plus dotted overrides (``fluid__spacing=...``)."""
    data = copy.deepcopy(data)
    for key, value in overrides.items():
        apply_override(data, key.replace("__", "."), value)
    return scene_from_dict(data, "<test>")


def restarted(scenes: list[Scene]) -> Iterator:
    """One Simulation of ``scenes[0]``, yielded once per scene, restarted each time
    from its state at t = 0 with that scene's gait (set_state, set_gait): a run as a
    fresh Simulation would start it, bit for bit, without a build (~3 s) each."""
    from snake_taichi.physics.model import Simulation

    sim = Simulation(scenes[0])
    start = sim.get_state()
    for scene in scenes:
        sim.set_state(start)
        sim.set_gait(scene)
        yield sim


def preset(name: str, **overrides) -> Scene:
    """A preset from scenes/ with overrides."""
    return scene_from(read_toml(SCENES / f"{name}.toml"), **overrides)


def periodic_box(n: int = 12, dx: float = 0.1, **overrides) -> Scene:
    """A fully periodic square of n x n fluid particles, no gravity."""
    data = {
        "scene": {"name": "periodic_box"},
        "domain": {
            "lower": [0.0, 0.0],
            "upper": [n * dx, n * dx],
            "walls": {w: "periodic" for w in ("x_min", "x_max", "y_min", "y_max")},
        },
        "fluid": {"spacing": dx},
        "sph": {"reference_speed": 1.0, "alpha": 0.1},
        "run": {"duration": 0.1},
        "render": {"enabled": False},
    }
    return scene_from(data, **overrides)


def towed_disc(
    fluid: bool,
    amplitude: float = 0.0,
    frequency: float = 0.0,
    walls=None,
    body_pressure: str = "mirrored",
):
    """One metaball disc towed at (0.2, 0) m/s in a periodic 1 x 0.8 m box of fluid."""
    data = {
        "domain": {
            "lower": [0.0, 0.0],
            "upper": [1.0, 0.8],
            "walls": walls or {w: "periodic" for w in ("x_min", "x_max", "y_min", "y_max")},
        },
        "fluid": {"spacing": 0.02, "enabled": fluid},
        "sph": {
            "reference_speed": 1.0,
            "alpha": 0.02,
            "viscosity": 1e-3,
            "body_pressure": body_pressure,
        },
        "bodies": [
            {
                "count": 1,
                "radius": [0.06],
                "mass": 10.0,
                "head": [0.3, 0.4],
                "motion": "towed",
                "tow_velocity": [0.2, 0.0],
                "tow_amplitude": amplitude,
                "tow_frequency": frequency,
                "gait": {"amplitude": 0.0},
            }
        ],
        "render": {"enabled": False},
    }
    return scene_from(data)


def towing_impulse(sim, steps: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Step a towed body's simulation; return the fluid's momentum gained, the impulse
    the body gave it, -sum F dt with each force evaluation weighed (dt_before +
    dt_after) / 2 as the kicks do, and sum |F| dt, the round-off's scale."""
    fluid = sim.kinds() == FLUID

    def fluid_momentum() -> np.ndarray:
        return (sim.masses()[fluid, None] * sim.velocities()[fluid].astype(np.float64)).sum(0)

    p0 = fluid_momentum()
    forces, dts = [sim.metaballs()["Ff"][0]], []
    for _ in range(steps):
        sim.step()
        sim.check()
        forces.append(sim.metaballs()["Ff"][0])
        dts.append(sim.dt)
    f, dt = np.asarray(forces), np.asarray(dts)
    impulse = -(0.5 * (f[:-1] + f[1:]) * dt[:, None]).sum(axis=0)
    return fluid_momentum() - p0, impulse, float(np.abs(f).sum(axis=0).max() * dt.mean())


@pytest.fixture
def vulkan():
    """Skip render tests without Vulkan locally; in CI (CI=true) a missing driver fails."""
    import os

    from snake_taichi.render.vulkan import vulkan_available

    if not vulkan_available():
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("CI=true but no Vulkan driver: render tests must not be skipped")
        pytest.skip("no Vulkan driver (install mesa-vulkan-drivers)")


def assert_same_particles(sim, kind0: np.ndarray, mass0: np.ndarray) -> None:
    """Each particle once, with its own kind and mass: a reorder that duplicated one
    particle and dropped another fails here (a sum of equal masses would not). A
    skinned chain's boundary masses follow its shape (Bodies.refresh_volumes), so
    there they are only checked to be positive; every other mass is its own."""
    pid = sim.get_state()["ps_pid"]
    assert np.array_equal(np.sort(pid), np.arange(len(kind0)))
    kind, mass = sim.kinds(), sim.masses()
    assert np.array_equal(kind, kind0)
    fixed = kind != BODY if sim.bodies.has_skin else np.ones(len(kind), bool)
    assert np.array_equal(mass[fixed], mass0[fixed])
    assert np.all(mass[~fixed] > 0.0)
