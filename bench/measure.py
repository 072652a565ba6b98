"""What a bench child measures in its own process: a case's steps, its stages, its
fields' bytes and its picture, and the swimmer against the dam break block for block."""

import math
import os
import statistics
import tempfile
import time
from pathlib import Path

from bench.cases import NO_RENDER, SWIMMING, scene_for


def child(
    case: str, n: int, threads: int, arch: str, blocks: int, block_steps: int, render: bool
) -> dict:
    """Measure one case in this process (called in a subprocess)."""
    import resource

    import taichi as ti

    from snake_taichi.physics import backend, pinning
    from snake_taichi.physics.model import Simulation

    t0 = time.perf_counter()
    scene = scene_for(case, n)
    sim = Simulation(scene, arch=arch, threads=threads)
    if case == SWIMMING:  # the state it swims in: wake, bent body, frequent rebuilds
        from snake_taichi.run import checkpoint

        checkpoint.load(sim, Path(os.environ["BENCH_CHECKPOINT"]))
    sim.step()
    ti.sync()
    compile_s = time.perf_counter() - t0
    times, rebuilds = [], []
    for _ in range(blocks):
        r0 = sim.rebuilds
        ti.sync()
        t = time.perf_counter()
        for _ in range(block_steps):
            sim.step()
        ti.sync()
        times.append((time.perf_counter() - t) / block_steps)
        rebuilds.append(sim.rebuilds - r0)
        sim.check()
    stages = stage_breakdown(sim, block_steps)
    # the neighbour lists rebuild every few steps: take each block's time without its
    # rebuilds, the median of those, and add the rebuilds' mean share back
    rebuild_ms, steps = stages["neighbour_grid"], blocks * block_steps
    pairs = zip(times, rebuilds, strict=True)
    clean = sorted(1e3 * t - r * rebuild_ms / block_steps for t, r in pairs)
    ms = clean[len(clean) // 2] + rebuild_ms * sum(rebuilds) / steps
    render_ms = render_cost(sim) if render else NO_RENDER
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    fields = field_bytes(sim)
    workers = len(pinning.pinned())  # before the reset forgets them
    backend.reset()
    return {
        "case": case,
        "n_fluid": sim.n_fluid,
        "n_total": sim.ps.n,
        "threads": threads,
        "arch": arch,
        "steps": blocks * block_steps,
        "ms_per_step": ms,
        "particle_steps_per_s": sim.n_fluid / (ms / 1e3),
        "stages_ms": stages,
        "rebuild_every": steps / sum(rebuilds) if sum(rebuilds) else None,
        "compile_s": compile_s,
        "peak_rss_mb": rss / 2**20,
        "bytes_per_particle": fields / sim.ps.n,
        "pinned_workers": workers,
        **render_ms,
    }


def alternating(n: int, threads: int, arch: str, blocks: int, block_steps: int) -> dict:
    """The swimming snake against the dam break at about ``n`` fluid particles, in one
    process, block for block (called in a subprocess): each block of ``block_steps``
    steps of one is followed by one of the other, rebuilds and all, so that both see the
    machine in the same seconds; the ratio is the median over the pairs of blocks."""
    import taichi as ti

    from snake_taichi.physics.model import Simulation
    from snake_taichi.run import checkpoint

    sims = {}
    for case in ("dam_break", SWIMMING):
        sim = Simulation(scene_for(case, n), arch=arch, threads=threads)
        if case == SWIMMING:
            checkpoint.load(sim, Path(os.environ["BENCH_CHECKPOINT"]))
        for _ in range(3):
            sim.step()
        sims[case] = sim
    ms: dict[str, list[float]] = {case: [] for case in sims}
    for _ in range(blocks):
        for case, sim in sims.items():
            ti.sync()
            t = time.perf_counter()
            for _ in range(block_steps):
                sim.step()
            ti.sync()
            ms[case].append(1e3 * (time.perf_counter() - t) / block_steps)
    n_fluid = {case: sim.n_fluid for case, sim in sims.items()}
    cost = {case: [m / n_fluid[case] for m in ms[case]] for case in sims}
    ratios = [s / d for s, d in zip(cost[SWIMMING], cost["dam_break"], strict=True)]
    return {
        "threads": threads,
        "n_fluid": n_fluid,
        "ms_per_step": {case: statistics.median(v) for case, v in ms.items()},
        "ratio": statistics.median(ratios),
        "ratio_range": [min(ratios), max(ratios)],
        "pairs": blocks,
        "block_steps": block_steps,
    }


def field_bytes(sim) -> int:
    """Bytes of every Taichi field the simulation allocated (all 32-bit)."""
    import taichi as ti

    total = 0
    for part in (sim.ps, sim.grid, sim.bodies, sim):
        for value in vars(part).values():
            if isinstance(value, ti.Field):
                comps = value.n * value.m if isinstance(value, ti.MatrixField) else 1
                total += math.prod(value.shape) * comps * 4
    return total


def stage_breakdown(sim, steps: int) -> dict[str, float]:
    """Median ms per call of each stage of the step, each run as its own kernel."""
    import taichi as ti

    b = sim.bodies

    @ti.kernel
    def density():
        sim.fluid.update_density(0.0)

    @ti.kernel
    def forces():
        sim.fluid.update_forces()

    @ti.kernel
    def bodies(t: ti.f32):
        if ti.static(b.active):
            b.update_forces(t)

    calls = {  # the step's own kernels, its forces kernel split in three
        "kick_drift": lambda: sim._drift_kernel(1e-9, sim.t),
        "neighbour_grid": sim._rebuild_kernel,
        "density": density,
        "forces": forces,
        "bodies": lambda: bodies(sim.t),
        "kick_checks": lambda: sim._finish_kernel(1e-9, 1.0),
    }
    out = {}
    for name, fn in calls.items():
        fn()
        ti.sync()
        times = []
        for _ in range(steps):
            t = time.perf_counter()
            fn()
            ti.sync()
            times.append(1e3 * (time.perf_counter() - t))
        out[name] = statistics.median(times)  # the machine's hiccups left out
    return out


def render_cost(sim, frames: int = 10) -> dict[str, float | None]:
    """ms per 1280x720 frame: the whole frame (draw, readback, composite, PNG, H.264),
    the picture alone (draw and readback), and GGUI's floor in the same process, an
    empty offscreen window's set_image and readback (issue 23, target 6)."""
    import dataclasses

    import taichi as ti

    from snake_taichi.render.scene3d import frame_writer
    from snake_taichi.render.vulkan import vulkan_available

    if not vulkan_available():
        return NO_RENDER
    scene = sim.scene
    sim.scene = dataclasses.replace(
        scene, render=dataclasses.replace(scene.render, width=1280, height=720, fps=1e9)
    )
    with tempfile.TemporaryDirectory() as tmp:
        fw = frame_writer(sim, Path(tmp))
        fw.write_frame()  # compiles the paint kernels; ms_per_frame leaves it out
        for _ in range(frames):
            fw.write_frame()
        # the same window (GGUI takes one per process): an empty image, set and read;
        # each picture beside a floor, so that the ratio is of pairs taken in the same
        # tens of milliseconds (this machine's speed drifts by a third within minutes)
        image = ti.Vector.field(4, ti.u8, (1280, 720))
        draw, floor = [], []
        for k in range(2 * frames + 1):
            t = time.perf_counter()
            if k % 2:
                fw.render()
            else:
                fw.canvas.set_image(image)
                fw.window.get_image_buffer_as_numpy()
            (draw if k % 2 else floor).append(1e3 * (time.perf_counter() - t))
        floor = floor[1:]  # the first set_image of the empty image uploads it anew
        fw.close()  # after the measurements: a 3D writer frees its window here
        ms = fw.ms_per_frame()
    sim.scene = scene
    return {
        "render_ms_per_frame": ms,
        "render_draw_ms": statistics.median(draw),
        "render_floor_ms": statistics.median(floor),
        "render_ratio": statistics.median(d / f for d, f in zip(draw, floor, strict=True)),
    }
