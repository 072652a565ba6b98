"""--show: a live GGUI window under Xvfb, and a one-line refusal without a display."""

import os
import shutil
import subprocess
import sys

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


@pytest.mark.usefixtures("vulkan")
def test_show_runs_a_live_window_under_xvfb(tmp_path) -> None:
    if shutil.which("xvfb-run") is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("CI=true but xvfb-run is missing (make setup installs xvfb)")
        pytest.skip("xvfb-run not installed")
    res = subprocess.run(
        [
            "xvfb-run",
            "-a",
            sys.executable,
            "-m",
            "snake_taichi",
            "run",
            str(SCENES / "sea_snake.toml"),
            "--show",
            "--duration",
            "0.2",
            "--out",
            str(tmp_path / "run"),
        ],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-2000:]
