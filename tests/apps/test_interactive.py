"""--show: a live GGUI window under Xvfb, and a one-line refusal without a display."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import imageio.v3 as iio
import pytest
from conftest import ROOT, SCENES

ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def test_show_without_display_exits_2(tmp_path) -> None:
    env = {k: v for k, v in ENV.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "snake_taichi",
            "run",
            str(SCENES / "metaballs_vacuum.toml"),
            "--show",
            "--out",
            str(tmp_path / "run"),
        ],
        capture_output=True,
        text=True,
        env=env,
    )
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "display" in lines[0] and "Traceback" not in res.stderr
    assert not (tmp_path / "run").exists()


def under_xvfb(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    if shutil.which("xvfb-run") is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("CI=true but xvfb-run is missing (make setup installs xvfb)")
        pytest.skip("xvfb-run not installed")
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1600x1200x24", sys.executable, *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=timeout)


def drive(case: str, *args: str) -> dict:
    """One case of live_driver.py in a window under Xvfb: its JSON result."""
    res = under_xvfb(str(ROOT / "tests" / "apps" / "live_driver.py"), case, *args)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.usefixtures("vulkan")
def test_force_sliders_reach_the_papers_force() -> None:
    got = drive("force_mode")
    assert got["size"] == [1280, 480]  # sea_snake's 1280 x 128 and a band: the minimum height
    assert got["refused"] == "--set: bodies.0.gait.frequency: got -1.0; allowed: >= 0.0 Hz"
    assert got["force_error"] < 1e-5  # -A M w^2 sin(w t + theta_i), with the new A and f


@pytest.mark.usefixtures("vulkan")
def test_curvature_sliders_reach_the_joints() -> None:
    got = drive("curvature_mode")
    assert got["sliders"] == ["curvature", "head_amplitude", "frequency", "phase_lag",
                              "heading_gain"]  # fmt: skip
    assert got["size"] == [1280, 536 + 300]
    assert got["angle_error"] < 1e-5  # the rest angles ds kappa_i sin(w t + theta_i) ramp


@pytest.mark.usefixtures("vulkan")
def test_the_duration_pauses_and_out_writes_the_changes(tmp_path) -> None:
    out = tmp_path / "live"
    got = drive("end", str(out))
    assert got["still"] and got["t_end"] >= 0.05 and got["after"] > got["t_end"]
    with (out / "changes.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["key"], float(r["value"])) for r in rows] == [
        ("phase_lag", 0.4),
        ("continue", 0.0),
        ("amplitude", 0.1),
    ]
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "ok" and run["live_gait"]["amplitude"] == 0.1
    assert [c["key"] for c in run["gait_changes"]] == ["phase_lag", "continue", "amplitude"]
    config = (out / "config.toml").read_text()  # the final gait reproduces the session
    assert "amplitude = 0.1\n" in config and "phase_lag = 0.4\n" in config
    assert (out / "thrust.csv").read_text().count("\n") > 3
    assert iio.imread(got["saved"]).shape == (480, 1280, 3)


@pytest.mark.usefixtures("vulkan")
def test_sigint_ends_a_live_run_cleanly(tmp_path) -> None:
    """The live window's --out folder ends as a signalled run's: closed, checkpointed."""
    if shutil.which("xvfb-run") is None:
        pytest.skip("xvfb-run not installed")
    out = tmp_path / "live"
    cmd = ["xvfb-run", "-a", sys.executable, "-m", "snake_taichi", "run", "sea_snake", "--show",
           "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    diag = out / "diagnostics.csv"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and not (diag.exists() and diag.read_text().count("\n") > 3):
        time.sleep(0.2)
    app = subprocess.run(["pgrep", "-f", "--", f"--out {out}"], capture_output=True, text=True)
    for pid in app.stdout.split():  # the app alone: xvfb-run would take the display away
        if int(pid) != proc.pid:
            os.kill(int(pid), signal.SIGINT)
    try:
        proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "interrupted" and (out / "checkpoint.npz").exists()
