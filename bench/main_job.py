"""The main job as ``make run`` runs it (issue 23, target 4): its wall time, the baseline
that a faster solver is measured against, in the same hour.

``python -m bench --main-job`` runs the Makefile's scene (``SCENE``, the HD sea snake)
with ``snake-taichi run`` in a child process, frames, video and plots included, into a
fresh folder under ``--out``, and records the child's wall time beside the run's own
numbers (run.json): its steps, stepping seconds, set-up and compile seconds, and the
frames it wrote. ``--main-set KEY=VALUE`` passes ``--set`` to the run (a shorter run,
for a quick look); the record says which were given.
"""

import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent


def make_run_scene(makefile: Path = ROOT / "Makefile") -> Path:
    """The scene ``make run`` renders: the Makefile's ``SCENE ?= ...``."""
    m = re.search(r"^SCENE \?= (\S+)$", makefile.read_text(), re.MULTILINE)
    if m is None:
        raise ValueError(f"{makefile}: no 'SCENE ?= ...' line")
    return ROOT / m.group(1)


def command(run_dir: Path, sets: list[str]) -> list[str]:
    """``make run``'s command line (``snake-taichi run $(SCENE)``), into ``run_dir``."""
    cmd = [sys.executable, "-m", "snake_taichi", "run", str(make_run_scene())]
    cmd += ["--out", str(run_dir)]
    for kv in sets:
        cmd += ["--set", kv]
    return cmd


def record(run_dir: Path, wall_s: float, sets: list[str]) -> dict[str, Any]:
    """The main job's row from its run folder and the child's wall time: where the wall
    time went (set-up, compile, stepping, the rest: frames, video, plots)."""
    run = json.loads((run_dir / "run.json").read_text())
    frames = len(list((run_dir / "frames").glob("frame_*.png")))
    rest = wall_s - run["setup_s"] - run["compile_s"] - run["wall_s"]
    return {
        "case": "main_job",
        "scene": run["scene"],
        "sets": list(sets),
        "wall_s": wall_s,
        "sim_time": run["sim_time"],
        "steps": run["steps"],
        "n_fluid": run["n_fluid"],
        "c0": run["c0"],
        "threads": run["threads"],
        "stepping_s": run["wall_s"],
        "particle_steps_per_s": run["particle_steps_per_s"],
        "setup_s": run["setup_s"],
        "compile_s": run["compile_s"],
        "frames": frames,
        "rest_s": rest,
        "rest_ms_per_frame": 1e3 * rest / frames if frames else None,
    }


def run_main_job(out: Path, sets: list[str]) -> dict[str, Any]:
    """Run the main job once in a child process; the row of :func:`record`."""
    out.mkdir(parents=True, exist_ok=True)
    parent = Path(tempfile.mkdtemp(prefix="main_job-", dir=out))
    run_dir = parent / "run"  # fresh: the run refuses a folder that exists
    start = time.perf_counter()
    res = subprocess.run(command(run_dir, sets), capture_output=True, text=True)
    wall = time.perf_counter() - start
    if res.returncode != 0:
        raise RuntimeError(f"main job failed ({res.returncode}): {res.stderr[-2000:]}")
    return record(run_dir, wall, sets)


def markdown(row: dict[str, Any]) -> str:
    """One line of the main job's record."""
    sets = " ".join(f"--set {kv}" for kv in row["sets"]) or "(the preset as it is)"
    threads = f"{row['threads']} threads" if row["threads"] else "every core"
    return (
        f"main job `{row['scene']}` {sets}: {row['wall_s']:.1f} s of wall time for "
        f"{row['sim_time']:.2f} s simulated, {row['steps']} steps at "
        f"{row['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s "
        f"({row['n_fluid']} fluid, c0 {row['c0']:.3g} m/s, {threads}); set-up (the "
        f"Simulation and its first kernels) {row['setup_s']:.1f} s, the first step "
        f"{row['compile_s']:.1f} s, stepping {row['stepping_s']:.1f} s, the rest "
        f"(start-up, frames, video, plots) {row['rest_s']:.1f} s over {row['frames']} "
        f"frames\n"
    )
