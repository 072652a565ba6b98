"""Every preset runs at its own resolution; a 3D fluid steps; the commands that list
presets and validate against data work."""

import json
import math

import numpy as np
import pytest
from conftest import SCENES, assert_same_particles, scene_from

from snake_taichi import load_scene
from snake_taichi.apps.cli import main
from snake_taichi.config import derive
from snake_taichi.config.chain import fluid_speed
from snake_taichi.config.presets import preset_names
from snake_taichi.physics.model import Simulation
from snake_taichi.setup.kinds import FLUID

PRESETS = sorted(p.stem for p in SCENES.glob("*.toml"))


def test_every_preset_is_listed() -> None:
    assert set(PRESETS) <= set(preset_names())
    assert {"sea_snake", "sea_snake_hd", "dam_break", "fluid_box"} <= set(PRESETS)


@pytest.mark.parametrize("name", PRESETS)
def test_preset_steps_at_its_own_resolution(name: str) -> None:
    scene = load_scene(name)
    sim = Simulation(scene)
    x0, n0, kind0, mass0 = sim.positions(), sim.n_particles, sim.kinds(), sim.masses()
    for _ in range(5):
        sim.step()
        sim.check()
    assert sim.steps == 5 and sim.t > 0.0
    assert np.all(np.isfinite(sim.positions())) and sim.n_particles == n0
    # every fluid particle moved less than a spacing in five steps (CFL <= 0.25 each)
    moved = np.linalg.norm(sim.positions() - x0, axis=1)[sim.kinds() == FLUID]
    if len(moved):
        assert moved.max() < scene.fluid.spacing
    assert_same_particles(sim, kind0, mass0)


def _box_3d(n: int = 10, dx: float = 0.05) -> dict:
    return {
        "scene": {"name": "box_3d"},
        "domain": {
            "lower": [0.0, 0.0, 0.0],
            "upper": [n * dx] * 3,
            "walls": {
                **{w: "periodic" for w in ("x_min", "x_max", "y_min", "y_max")},
                "z_min": "particles",
                "z_max": "reflect",
            },
        },
        "fluid": {
            "spacing": dx,
            "fill_domain": False,
            "blocks": [{"lower": [0.0, 0.0, 0.0], "upper": [n * dx, n * dx, 0.75 * n * dx]}],
        },
        "sph": {"reference_speed": 1.0, "gravity": [0.0, 0.0, -9.81], "density": "continuity"},
        "run": {"duration": 0.05},
        "render": {"enabled": False},
    }


# The paper's scene keeps its c0 = 5 m/s (Ma ~ 0.2 by check): at c0 = 10 its travelling
# waves stop near t = 6.8 s (docs/physics.md, "The paper's scene").
PAPER_MACH = {"sea_snake"}


@pytest.mark.parametrize("name", PRESETS)
def test_every_swimming_preset_keeps_ma_within_0_1(name: str) -> None:
    """WCSPH's density holds to ~1% only at Ma <= 0.1: every preset with fluid and a
    moving body sets c0 at least 10 times the fluid speed its bodies command (check's
    estimate, config.chain.fluid_speed), the paper's scene excepted."""
    scene = load_scene(name)
    if not scene.fluid.enabled or not scene.bodies:
        pytest.skip("no fluid or no body")
    mach = max(fluid_speed(b) for b in scene.bodies) / derive(scene).c0
    if name in PAPER_MACH:
        assert mach > 0.1  # still the paper's set-up: drop it from PAPER_MACH when not
    else:
        assert mach <= 0.1 + 1e-9


def test_3d_water_layer_under_gravity_stays_at_rest() -> None:
    """A periodic 3D layer of depth H on an SPH floor starts hydrostatic and stays so.

    Oracles: it does not fall (free fall would sink its mean height by g t^2 / 2, 1.6
    spacings in these 80 steps); a start-up imbalance of at most the whole head
    rho0 g H drives acoustic velocities under g H / c0 (Delta p = rho0 c0 v); and
    the layer is laterally uniform, so horizontal velocities stay at round-off.
    """
    scene = scene_from(_box_3d())
    sim = Simulation(scene)
    assert sim.dim == 3 and sim.n_fluid == 10 * 10 * 8 and sim.n_wall == 10 * 10 * 3
    fluid = sim.kinds() == FLUID
    kind0, mass0 = sim.kinds(), sim.masses()
    z0 = sim.positions()[fluid, 2].mean()
    for _ in range(80):
        sim.step()
        sim.check()
    g, depth, c0, dx = 9.81, 0.4, sim.der.c0, scene.fluid.spacing
    v = sim.velocities()[fluid]
    x = sim.positions()[fluid]
    assert abs(x[:, 2].mean() - z0) < 0.05 * dx < 0.5 * g * sim.t**2
    assert np.abs(v[:, 2]).max() < g * depth / c0
    assert np.abs(v[:, :2]).max() < 1e-3 * np.abs(v[:, 2]).max()
    assert x[:, 2].min() > 0.0 and np.all((x[:, :2] >= 0.0) & (x[:, :2] < 0.5))
    assert_same_particles(sim, kind0, mass0)


def test_scenes_command_lists_every_preset_with_its_description(capsys) -> None:
    assert main(["scenes"]) == 0
    out = capsys.readouterr().out.splitlines()
    listed = {line.split()[0]: line for line in out}
    assert set(PRESETS) <= set(listed)
    assert "Martin & Moyce" in listed["dam_break"]


def test_validate_runs_the_convergence_study(tmp_path, capsys) -> None:
    out = tmp_path / "conv"
    code = main(["validate", "--resolutions", "4,6", "--duration", "0.05", "--out", str(out)])
    assert code == 0
    data = json.loads((out / "convergence.json").read_text())
    assert [r["resolution"] for r in data["results"]] == [4, 6]
    for r in data["results"]:
        assert r["exit"] == 0 and math.isfinite(r["mean_abs_dZ"])
        assert (out / f"a_over_{r['resolution']}" / "dam_break.csv").exists()
    assert (out / "convergence.png").stat().st_size > 1000
    assert "a/dx =    4" in capsys.readouterr().out


def test_validate_runs_the_towed_cylinder(tmp_path, capsys, monkeypatch) -> None:
    from snake_taichi.run import convergence

    out = tmp_path / "tow"
    args = ["validate", "--case", "towed_cylinder", "--resolutions", "4", "--duration", "0.4"]
    assert main([*args, "--out", str(out)]) == 0
    (r,) = json.loads((out / "towed_cylinder.json").read_text())["results"]
    assert r["resolution"] == 4 and r["exit"] == 0 and r["reynolds"] == pytest.approx(20.0)
    assert r["error"] == pytest.approx(r["drag_coefficient"] / 2.05 - 1.0)
    parts = r["drag_coefficient_pressure"] + r["drag_coefficient_viscous"]
    assert parts == pytest.approx(r["drag_coefficient"], rel=1e-5)
    assert "vs 2.05" in capsys.readouterr().out
    # a channel 1.5 times as long and as wide, the cylinder at the same relative place:
    # only the scene each run would get is under test, so the run is replaced
    scenes = []

    def fake_run(path, spacing, run_dir, arch, threads, extra):
        scenes.append(convergence.scene_at(path, spacing, extra))
        run_dir.mkdir()
        (run_dir / "run.json").write_text(json.dumps({"drag_coefficient": 2.0}))
        return 0, 1.0

    monkeypatch.setattr(convergence, "_run_at", fake_run)
    wide = tmp_path / "wide"
    assert main([*args, "--domain-scale", "1.5", "--out", str(wide)]) == 0
    (scene,) = scenes
    assert scene.domain.upper == pytest.approx([4.5, 3.0])
    assert scene.bodies[0].head == pytest.approx([1.125, 1.5])
    base = load_scene("towed_cylinder").domain.sponge.length
    assert scene.domain.sponge.length == pytest.approx(1.5 * base)
    assert scene.fluid.spacing == pytest.approx(0.1 / 4) and scene.run.duration == 0.4
    assert main([*args, "--domain-scale", "-1", "--out", str(tmp_path / "bad")]) == 2


def test_the_eel_preset_carries_carlings_kinematics() -> None:
    """eel_2d's midline is Carling, Williams & Bowtell's (1998): at every metaball's
    centre s_i (from the head's rim) the lateral amplitude is 0.125 L (s_i/L +
    0.03125) / 1.03125, and the wave spans one body length (lambda = L, V = f L)."""
    from snake_taichi.config.chain import body_length, chain_centres, gait_amplitudes

    body = load_scene("eel_2d").bodies[0]
    length = body_length(body)
    assert length == pytest.approx(1.0, abs=1e-3)
    centres = chain_centres(body)
    s = body.radius[0] + np.linalg.norm(centres - centres[0], axis=1)
    carling = 0.125 * length * (s / length + 0.03125) / 1.03125
    assert gait_amplitudes(body) == pytest.approx(carling, rel=2e-3)
    wavelength = 2 * math.pi * body.spacing / body.gait.phase_lag
    assert wavelength == pytest.approx(length, rel=1e-3)
    # of uniform density, neutrally buoyant: rho0 times the outline's area (its links'
    # trapezoids and the two end half discs), heavier where it is wider
    from snake_taichi.config.chain import body_radii
    from snake_taichi.setup.chain import make_chain

    r = np.asarray(body_radii(body))
    area = np.sum((r[:-1] + r[1:]) * body.spacing) + 0.5 * math.pi * (r[0] ** 2 + r[-1] ** 2)
    chain = make_chain(body, 1.0)
    assert chain.total_mass == pytest.approx(1000.0 * area, rel=0.01)
    assert np.all(np.diff(chain.masses[1:-1]) < 0)


def test_validate_eel_compares_the_slip_ratio_with_carlings(tmp_path, capsys, monkeypatch) -> None:
    """The eel case runs the preset at fluid.spacing = L / N and tables U/V against 0.77
    with the 15% band; here each run is replaced by its run.json, so that only the
    command's own arithmetic and files are under test."""
    from snake_taichi.run import convergence

    spacings = []

    def fake_run(path, spacing, run_dir, arch, threads, extra):
        spacings.append(spacing)
        run_dir.mkdir()
        slip = 0.7 if len(spacings) == 1 else 0.5
        run = {"slip_ratio": slip, "mean_speed": slip, "strouhal": 0.5, "reynolds": 900.0}
        (run_dir / "run.json").write_text(json.dumps(run))
        return 0, 1.0

    monkeypatch.setattr(convergence, "_run_at", fake_run)
    out = tmp_path / "eel"
    assert (
        main(["validate", "--case", "eel_2d", "--resolutions", "100,150", "--out", str(out)]) == 0
    )
    assert spacings == pytest.approx([0.01, 1.0 / 150], rel=1e-3)
    data = json.loads((out / "eel_2d.json").read_text())
    assert data["reference"] == 0.77 and data["band"] == 0.15
    near, far = data["results"]
    assert near["error"] == pytest.approx(0.7 / 0.77 - 1.0) and near["within_band"]
    assert far["error"] == pytest.approx(0.5 / 0.77 - 1.0) and not far["within_band"]
    assert "vs 0.77" in capsys.readouterr().out


def test_validate_eel_extrapolates_from_three_resolutions(tmp_path, capsys, monkeypatch) -> None:
    """With three resolutions the eel case adds the slip ratio's Richardson limit and
    its observed order: here the fake runs' slips lie on 0.6 - 8 N^-1, so the limit
    is 0.6 (-22% against 0.77), at order 1."""
    from snake_taichi.run import convergence

    def fake_run(path, spacing, run_dir, arch, threads, extra):
        run_dir.mkdir()
        slip = 0.6 - 8.0 * spacing  # L = 1 m: spacing = 1 / N
        run = {"slip_ratio": slip, "mean_speed": slip, "strouhal": 0.5, "reynolds": 900.0}
        (run_dir / "run.json").write_text(json.dumps(run))
        return 0, 1.0

    monkeypatch.setattr(convergence, "_run_at", fake_run)
    out = tmp_path / "eel"
    args = ["validate", "--case", "eel_2d", "--resolutions", "50,100,141", "--out", str(out)]
    assert main(args) == 0
    est = json.loads((out / "eel_2d.json").read_text())["extrapolated"]
    assert est["resolutions"] == [50, 100, 141]
    assert est["order"] == pytest.approx(1.0, rel=1e-3)
    assert est["limit"] == pytest.approx(0.6, rel=1e-3)
    assert est["error"] == pytest.approx(0.6 / 0.77 - 1.0, rel=1e-2)
    assert "U/V extrapolated" in capsys.readouterr().out
