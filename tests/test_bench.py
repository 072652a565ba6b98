"""The benchmark runs at a tiny size and reports its documented fields."""

import json
import os
import subprocess
import sys

from conftest import ROOT

from bench.__main__ import FIELDS


def test_bench_quick(tmp_path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    res = subprocess.run(
        [sys.executable, "-m", "bench", "--quick", "--cases", "dam_break", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr
    data = json.loads((tmp_path / "bench.json").read_text())
    row = data["rows"][0]
    for key in FIELDS:
        assert key in row, key
    assert row["particle_steps_per_s"] > 0 and row["ms_per_step"] > 0
    assert set(row["stages_ms"]) == {
        "kick_drift",
        "neighbour_grid",
        "density",
        "forces",
        "bodies",
        "kick_checks",
    }
    assert row["bytes_per_particle"] > 0 and row["warm_compile_s"] > 0
    assert (tmp_path / "bench.md").read_text().startswith("| case |")
    assert (tmp_path / "scaling.png").stat().st_size > 1000
