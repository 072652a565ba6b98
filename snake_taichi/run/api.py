"""One run from a script: ``snake_taichi.run(scene, out=..., render=True)``.

It makes the command line's run folder, with the same files and checks: the scene is
checked against the memory before any field exists, the folder must be new or empty,
a rendered run needs Vulkan. It returns a :class:`RunResult` when the simulation
ends; a blow-up raises :class:`SimulationError` with the command line's message, and
SIGINT raises :class:`KeyboardInterrupt`, both after the folder is complete.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..config.load import load_scene
from ..config.schema import Scene
from .preflight import preflight
from .results import RunResult, open_run
from .runner import Runner, RunOptions
from .writers import check_writable, new_run_dir


def execute(scene: Scene, run_dir: Path, opts: RunOptions, resume: bool = False) -> Runner:
    """Run ``scene`` into ``run_dir``; a new folder is removed if the run cannot start.
    The runner's ``code`` is the exit status (0, 3, 130 or 143)."""
    try:
        runner = Runner(scene, run_dir, opts, resume=resume)
    except BaseException:
        if not resume:
            shutil.rmtree(run_dir, ignore_errors=True)
        raise
    runner.code = runner.run()
    return runner


def run(
    scene: Scene | str | Path,
    out: str | Path | None = None,
    render: bool = False,
    *,
    set: Mapping[str, Any] | None = None,  # noqa: A002 - the --set of the command line
    arch: str = "cpu",
    threads: int = 0,
    snapshots: int = 0,
    progress: bool = False,
) -> RunResult:
    """Run a scene (a :class:`Scene`, a preset name or a TOML path, with ``set``
    overrides as on the command line) into ``out`` (default renders/<scene>-<time>)."""
    if not isinstance(scene, Scene) or set:
        scene = load_scene(scene, set=set)
    preflight(scene, scene.scene.name)
    render = render and scene.render.enabled
    if render:
        from ..render.vulkan import check_vulkan

        check_vulkan()
    check_writable(out)
    run_dir = new_run_dir(scene.scene.name, out)
    opts = RunOptions(
        arch=arch, threads=threads, render=render, snapshots=snapshots, progress=progress
    )
    runner = execute(scene, run_dir, opts)
    if runner.failure is not None:
        raise runner.failure
    if runner.signal is not None:
        raise KeyboardInterrupt(f"interrupted at t = {runner.sim.t:.6g} s; the run is in {run_dir}")
    return open_run(run_dir)
