"""examples/ runs at its tiny size, through the public API only."""

import ast
import csv
import json
import os
import subprocess
import sys

import pytest
from conftest import ROOT

EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def test_there_are_the_four_examples() -> None:
    names = {p.stem for p in EXAMPLES}
    assert names == {"frequency_sweep", "custom_scene", "vorticity_snapshots", "towed_drag"}


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_examples_import_only_the_public_api(path) -> None:
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            assert not (node.module or "").startswith("snake_taichi"), node.module
        if isinstance(node, ast.Import):
            assert not any(a.name.startswith("snake_taichi.") for a in node.names)
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            if node.value.id == "st":
                import snake_taichi

                assert node.attr in snake_taichi.__all__, node.attr


def run_example(name: str, out) -> str:
    res = subprocess.run(
        [sys.executable, str(ROOT / "examples" / f"{name}.py"), "--tiny", "--out", str(out)],
        capture_output=True,
        text=True,
        env=ENV,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout


def test_frequency_sweep(tmp_path) -> None:
    out = tmp_path / "sweep"
    run_example("frequency_sweep", out)
    with (out / "u_vs_f.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["frequency"]) for r in rows] == [1.0, 2.0]
    for r in rows:  # each case is a complete run folder with the speed it reported
        case = json.loads((out / f"f{float(r['frequency']):g}" / "run.json").read_text())
        assert case["status"] == "ok" and case["mean_speed"] == float(r["mean_speed"])
    assert (out / "u_vs_f.png").stat().st_size > 0


@pytest.mark.usefixtures("vulkan")
def test_custom_scene(tmp_path) -> None:
    out = tmp_path / "eel"
    stdout = run_example("custom_scene", out)
    run = json.loads((out / "run.json").read_text())
    assert run["scene"] == "custom_eel" and run["status"] == "ok"
    assert (out / "swim.mp4").stat().st_size > 0 and "fluid particles" in stdout
    assert "count = 9" in (out / "config.toml").read_text()


def test_vorticity_snapshots(tmp_path) -> None:
    out = tmp_path / "vort"
    stdout = run_example("vorticity_snapshots", out)
    assert (out / "vorticity.png").stat().st_size > 0
    assert len(list((out / "snapshots").glob("*.npz"))) >= 3 and "snapshots" in stdout


def test_towed_drag(tmp_path) -> None:
    out = tmp_path / "drag"
    stdout = run_example("towed_drag", out)
    run = json.loads((out / "re20" / "run.json").read_text())
    assert run["drag_coefficient"] > 0 and f"C_D = {run['drag_coefficient']:.3f}" in stdout
    assert (out / "drag.png").stat().st_size > 0
