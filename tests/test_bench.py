"""The benchmark runs at a tiny size and reports its documented fields."""

import json
import os
import subprocess
import sys

import pytest
from conftest import ROOT

from bench.cases import FIELDS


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
    # --quick: the spacing rescaled so that the column holds ~2000 fluid particles
    assert row["n_fluid"] == pytest.approx(2000, rel=0.1)
    assert row["ms_per_step"] > 0 and row["particle_steps_per_s"] > 0  # speed: not asserted
    assert set(row["stages_ms"]) == {
        "kick_drift",
        "neighbour_grid",
        "density",
        "forces",
        "bodies",
        "kick_checks",
    }
    # the particle fields alone take ~100 B (particles.py), the lists ~4 B per slot
    assert 100 < row["bytes_per_particle"] < 1000
    assert 0 < row["warm_compile_s"] < row["cold_compile_s"]  # the offline cache hit
    host = data["machine"]
    assert host["cpus"] >= 1 and host["cpu"]
    assert host["compile"] == os.environ["SNAKE_TAICHI_COMPILE"]  # conftest sets "fast"
    assert len(host["reference_ms"]) == 2 and all(0 < ms < 1e4 for ms in host["reference_ms"])
    table = (tmp_path / "bench.md").read_text()
    assert table.startswith("| case |") and "reference workload" in table
    assert (tmp_path / "scaling.png").stat().st_size > 1000


def test_bench_rejects_a_size_too_coarse_for_the_case(tmp_path) -> None:
    # 1000 fluid particles in the HD channel: spacing 6 cm, under 2 across a metaball
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    res = subprocess.run(
        [sys.executable, "-m", "bench", "--sizes", "1000", "--cases", "sea_snake_hd"]
        + ["--out", str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=120,
    )
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "sea_snake_hd at 1000" in lines[0] and "fluid.spacing" in lines[0]
    assert not (tmp_path / "bench.json").exists()


def test_probe_result_line_is_parsed_and_set_beside_the_dam_break() -> None:
    from bench.probe import parse_probe, probe_markdown

    out = (
        "warmup(3 steps incl. JIT) 2.10s; timed 150 steps in 2.7s\n"
        "RESULT variant=sortc rx=2 ry=1 f32 Nf=100000 N=104000 fluid_psteps/s: "
        "mean=5.30e+06 median_blk=5.44e+06 best_blk=5.60e+06 (all-particle best 5.8e+06)\n"
    )
    assert parse_probe(out) == 5.44e6
    probes = [{"variant": "sortc", "n": 100000, "threads": 2, "particle_steps_per_s": 5.44e6}]
    rows = [{"case": "dam_break", "n_fluid": 100128, "threads": 2, "particle_steps_per_s": 2.72e6}]
    table = probe_markdown(probes, rows)
    assert "| sortc | 100000 | 2 | 5.44 | 0.50 |" in table


def test_versus_probe_takes_each_ratio_within_its_round(tmp_path) -> None:
    from bench.versus import versus_markdown, versus_rounds

    # a stand-in that prints the probe's RESULT line: 5 M as it is, 4 M when run by
    # bench/pinned_probe.py (which pins the workers of a ti.init the stand-in lacks)
    probe = tmp_path / "probe.py"
    probe.write_text(
        "import sys\n"
        "m = 4.0e6 if 'snake_taichi.physics.pinning' in sys.modules else 5.0e6\n"
        "print(f'RESULT variant=sortc f32 fluid_psteps/s: mean=5e6 median_blk={m} "
        "best_blk=5.5e6')\n"
    )
    speeds, calls = iter([9e9, 2.5e6, 4.0e6, 5.0e6]), []  # the compile, then each round

    def measure(case, n, threads, arch, blocks, steps, render, cache):
        calls.append((case, blocks, steps, render))
        return {"particle_steps_per_s": next(speeds), "n_fluid": 100128}

    res = versus_rounds(measure, probe, 100000, 2, "cpu", 3)
    assert calls[0] == ("dam_break", 1, 1, False)  # the compile, not timed
    assert all(c == ("dam_break", 5, 20, False) for c in calls[1:]) and len(calls) == 4
    assert res["ratios"] == [0.5, 0.8, 1.0] and res["ratio"] == 0.8
    assert res["probe"] == [5e6] * 3 and res["probe_pinned"] == [4e6] * 3
    assert res["ratios_pinned"] == [0.625, 1.0, 1.25] and res["ratio_pinned"] == 1.0
    assert res["probe_pinned_workers"] == [0, 0, 0]  # the stand-in has no ti.init to pin
    table = versus_markdown([res])
    row = "| 100128 | 2 | 3 | 4.00 | 5.00 | 0.80 (0.50 to 1.00) | 0.50, 0.80, 1.00 | 4.00 |"
    assert row + " 1.00 (0.62 to 1.25) |" in table


def test_main_job_runs_what_make_run_runs_and_splits_its_wall_time(tmp_path) -> None:
    """The main job's command is ``make run``'s (the Makefile's SCENE), and its record
    splits the child's wall time into set-up, first step, stepping and the rest."""
    from bench import main_job

    scene = main_job.make_run_scene()
    assert scene == ROOT / "scenes" / "sea_snake_hd.toml" and scene.exists()
    cmd = main_job.command(tmp_path / "run", ["run.duration=1.0"])
    assert cmd[1:5] == ["-m", "snake_taichi", "run", str(scene)]
    assert cmd[5:] == ["--out", str(tmp_path / "run"), "--set", "run.duration=1.0"]
    run_dir = tmp_path / "run"
    (run_dir / "frames").mkdir(parents=True)
    for k in range(4):
        (run_dir / "frames" / f"frame_{k:05d}.png").write_bytes(b"")
    run = {"scene": "sea_snake_hd", "sim_time": 1.0, "steps": 100, "n_fluid": 9000, "c0": 6.0}
    run |= {"threads": 0, "wall_s": 5.0, "particle_steps_per_s": 1.8e5}
    run |= {"setup_s": 3.0, "compile_s": 1.0}
    (run_dir / "run.json").write_text(json.dumps(run))
    row = main_job.record(run_dir, 11.0, ["run.duration=1.0"])
    assert row["frames"] == 4 and row["rest_s"] == pytest.approx(2.0)
    assert row["rest_ms_per_frame"] == pytest.approx(500.0)
    line = main_job.markdown(row)
    assert "11.0 s of wall time" in line and "every core" in line and "over 4 frames" in line
