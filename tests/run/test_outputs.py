"""The run folder: names that scripts rely on, snapshots, PLY, and a missing driver."""

import io
import json
import math
import zlib

import imageio.v3 as iio
import numpy as np
import pytest
from conftest import SCENES

from snake_taichi import load_scene
from snake_taichi.apps.cli import main
from snake_taichi.config.chain import body_length
from snake_taichi.data import read_csv
from snake_taichi.render import vulkan as render
from snake_taichi.render.png import encode_png
from snake_taichi.run.swim import SUMMARY_KEYS, THRUST_COLUMNS

RUN_KEYS = (
    "scene",
    "arch",
    "n_fluid",
    "n_total",
    "steps",
    "sim_time",
    "wall_s",
    "particle_steps_per_s",
    "status",
)


def test_fluid_box_run_folder(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    code = main(
        [
            "run",
            str(SCENES / "fluid_box.toml"),
            "--duration",
            "0.1",
            "--no-render",
            "--snapshots",
            "10",
            "--export-ply",
            "15",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    run = json.loads((out / "run.json").read_text())
    for key in RUN_KEYS:
        assert key in run
    assert run["status"] == "ok" and run["n_fluid"] == 1000 and run["sim_time"] >= 0.1
    # the rate excludes the first step, which compiles: fluid x timed steps / their time
    rate = run["n_fluid"] * (run["steps"] - 1) / run["wall_s"]
    assert run["particle_steps_per_s"] == pytest.approx(rate, rel=1e-9)
    header = (out / "diagnostics.csv").read_text().splitlines()[0]
    assert header == "t,dt,kinetic_energy,momentum_x,momentum_y,max_speed,max_density_error"
    snaps = sorted((out / "snapshots").glob("*.npz"))
    assert len(snaps) >= run["steps"] // 10 + 1  # every 10 steps and the last
    with np.load(snaps[-1]) as s:
        assert s["x"].shape == (1000, 2) and s["v"].shape == (1000, 2)
        assert s["rho"].shape == s["p"].shape == s["kind"].shape == (1000,)
        assert s["t"].shape == () and float(s["t"]) >= 0.1
    ply = sorted((out / "ply").glob("*.ply"))
    assert len(ply) == run["steps"] // 15
    lines = ply[0].read_text().splitlines()
    assert lines[0] == "ply" and "element vertex 1000" in lines
    assert len(lines) == lines.index("end_header") + 1 + 1000
    assert (out / "diagnostics.png").stat().st_size > 1000


def test_swim_summary_keys(tmp_path) -> None:
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                str(SCENES / "sea_snake.toml"),
                "--set",
                "sph.viscosity=1e-4",
                "--duration",
                "1.2",
                "--no-render",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    run = json.loads((out / "run.json").read_text())
    for key in SUMMARY_KEYS:  # the paper's force gait has no heading hold to saturate
        assert (run[key] is None) == (key == "heading_hold_saturation"), key
    # the summary's definitions (run/swim.py), from its own numbers: f = 1 Hz
    length = body_length(load_scene(SCENES / "sea_snake.toml").bodies[0])
    u, amp = run["mean_speed"], run["tail_amplitude"]
    assert run["strouhal"] == pytest.approx(2 * 1.0 * amp / u, rel=1e-9)
    assert run["stride_length"] == pytest.approx(u / 1.0 / length, rel=1e-6)
    assert run["reynolds"] == pytest.approx(abs(u) * length / 1e-4, rel=1e-6)
    assert run["reynolds_effective"] == pytest.approx(abs(u) * length / run["nu_eff"], rel=1e-6)
    omega_a_l = 2 * math.pi * 1.0 * amp * length
    assert run["swimming_number"] == pytest.approx(omega_a_l / 1e-4, rel=1e-6)
    header = (out / "thrust.csv").read_text().splitlines()[0]
    assert header == ",".join(THRUST_COLUMNS)
    assert header.endswith("fx_pressure,fy_pressure,fx_viscous,fy_viscous,mz,hold_curvature")
    thrust = read_csv(out / "thrust.csv")
    parts = thrust["fx_pressure"] + thrust["fx_viscous"]
    assert np.allclose(parts, thrust["fx"], rtol=1e-5, atol=1e-6 * np.abs(thrust["fx"]).max())
    assert np.abs(thrust["fx_viscous"]).max() > 0  # the viscosity does act


def test_missing_vulkan_stops_before_simulating(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(render, "vulkan_available", lambda: False)
    out = tmp_path / "run"
    code = main(["run", str(SCENES / "sea_snake.toml"), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "mesa-vulkan-drivers" in err[0] and "--no-render" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("shape", [(1, 1), (7, 13), (64, 320), (720, 1280)])
def test_png_frames_decode_to_the_same_pixels(shape) -> None:
    # our encoder (filter 0, zlib 1) read back by an independent decoder (Pillow)
    img = np.random.default_rng(3).integers(0, 256, size=(*shape, 3), dtype=np.uint8)
    img[: shape[0] // 2] = (15, 18, 26)  # a flat band, as the background is
    png = encode_png(img)
    back = iio.imread(io.BytesIO(png), extension=".png")
    assert back.dtype == np.uint8 and np.array_equal(back, img)
    # the bands deflated apart make one zlib stream (zlib checks its Adler-32)
    start = png.index(b"IDAT") + 4
    size = int.from_bytes(png[start - 8 : start - 4], "big")
    raw = np.frombuffer(zlib.decompress(png[start : start + size]), dtype=np.uint8)
    raw = raw.reshape(shape[0], 3 * shape[1] + 1)
    assert not raw[:, 0].any() and np.array_equal(raw[:, 1:].reshape(img.shape), img)
