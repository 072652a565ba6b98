"""Blow-ups stop cleanly; runs are reproducible; interrupted runs resume exactly."""

import json
import os
import subprocess
import sys

from conftest import ROOT, SCENES

ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "snake_taichi", *args],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=cwd,
    )


def test_unstable_run_stops_with_status_3(tmp_path) -> None:
    out = tmp_path / "run"
    res = cli(
        "run",
        str(SCENES / "fluid_box.toml"),
        "--no-render",
        "--set",
        "time.cfl=5",
        "--out",
        str(out),
    )
    assert res.returncode == 3, res.stderr
    msg = res.stderr.strip().splitlines()[-1]
    assert "step" in msg and "t =" in msg and "cfl" in msg.lower()
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "failed" and run["steps"] < 50
    assert (out / "snapshots" / "snapshot_last_good.npz").exists()
    assert (out / "diagnostics.csv").read_text().count("\n") >= 2


def test_identical_runs_are_bitwise_identical(tmp_path) -> None:
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        res = cli(
            "run",
            str(SCENES / "sea_snake.toml"),
            "--no-render",
            "--duration",
            "0.4",
            "--out",
            str(out),
        )
        assert res.returncode == 0, res.stderr
    for name in ("diagnostics.csv", "thrust.csv", "metaballs.csv"):
        a, b = (outs[0] / name).read_bytes(), (outs[1] / name).read_bytes()
        assert a == b and a.count(b"\n") > 10, name


def test_resume_matches_straight_run(tmp_path) -> None:
    straight, split = tmp_path / "straight", tmp_path / "split"
    base = ["--no-render", "--set", "run.output_interval=0.02"]
    res = cli(
        "run", str(SCENES / "sea_snake.toml"), *base, "--duration", "0.6", "--out", str(straight)
    )
    assert res.returncode == 0, res.stderr
    res = cli(
        "run", str(SCENES / "sea_snake.toml"), *base, "--duration", "0.3", "--out", str(split)
    )
    assert res.returncode == 0, res.stderr
    res = cli("resume", str(split), "--no-render", "--duration", "0.6")
    assert res.returncode == 0, res.stderr
    for name in ("diagnostics.csv", "thrust.csv", "metaballs.csv"):
        a, b = (straight / name).read_text(), (split / name).read_text()
        assert a == b, name
    assert json.loads((split / "run.json").read_text())["resumed"] is True


def test_check_prints_derived_quantities() -> None:
    res = cli("check", str(SCENES / "sea_snake_hd.toml"))
    assert res.returncode == 0, res.stderr
    for word in (
        "particles",
        "smoothing h",
        "sound speed c0",
        "time step",
        "steps",
        "memory",
        "wall time",
    ):
        assert word in res.stdout
    assert "Starting on arch" not in res.stdout  # check allocates nothing, starts no backend
