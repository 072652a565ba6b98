"""Benchmark: 2D dam break and HD sea snake at 10k, 100k and 1M fluid particles; the HD
snake restarted from a checkpoint after 5 s of swimming, and the 3D dam break (both at
most 100k).

Each case runs in a child process (clean peak memory, and a fresh or a warm Taichi
offline cache for cold and warm compile times). Timing excludes compilation, syncs
before each clock read, and reports the median of several blocks of steps.

    python -m bench                 # the full table (minutes to tens of minutes)
    python -m bench --quick         # a tiny size, seconds (what CI runs)
    python -m bench --main-job      # make run's main job, timed whole (bench/main_job.py)
"""

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bench import main_job
from snake_taichi.config import ConfigError
from snake_taichi.physics import backend, keep_awake

ROOT = Path(__file__).resolve().parent.parent
SIZES = (10_000, 100_000, 1_000_000)
SWIMMING = "sea_snake_hd_swimming"  # the HD snake restarted after SWIM_S of swimming
QUICK = {"dam_break": 2000, "sea_snake_hd": 4000, SWIMMING: 4000, "dam_break_3d": 2000}
QUICK["sea_snake_3d"] = 10_000  # fewer: dx would pass the spheres' radius (0.04 m)
CASES = ("dam_break", "sea_snake_hd", SWIMMING, "dam_break_3d", "sea_snake_3d")
MAX_N = {SWIMMING: 100_000, "dam_break_3d": 100_000, "sea_snake_3d": 100_000}  # larger: hours
THREE_D = {"dam_break_3d": "3D dam break", "sea_snake_3d": "3D snake"}
SWIM_S = {False: 5.0, True: 0.2}  # seconds swum before the restart (full, --quick)
CHECKPOINTS = ROOT / "renders" / "bench-checkpoints"
FIELDS = (
    "case",
    "n_fluid",
    "n_total",
    "threads",
    "arch",
    "steps",
    "ms_per_step",
    "particle_steps_per_s",
    "stages_ms",
    "rebuild_every",
    "cold_compile_s",
    "warm_compile_s",
    "peak_rss_mb",
    "bytes_per_particle",
    "render_ms_per_frame",
    "render_draw_ms",
    "render_floor_ms",
    "render_ratio",
)
NO_RENDER = dict.fromkeys(FIELDS[-4:])  # a row without a picture measured


def scene_for(case: str, n: int):
    """The case's preset, rescaled to about ``n`` fluid particles."""
    from snake_taichi.config import load_scene

    path = ROOT / "scenes" / f"{'sea_snake_hd' if case == SWIMMING else case}.toml"
    if case == "dam_break":
        dx = 0.05715 * math.sqrt(2.0 / n)  # column a x 2a
    elif case == "dam_break_3d":
        dx = (0.1 * 0.15 * 0.1 / n) ** (1.0 / 3.0)  # the preset's column
    elif case == "sea_snake_3d":
        dx = (2.4 * 0.8 * 0.3 / n) ** (1.0 / 3.0)  # channel 2.4 m x 0.8 m x 0.3 m
    else:
        dx = math.sqrt(3.0 * 1.2 / n)  # channel 3 m x 1.2 m
    return load_scene(path, [f"fluid.spacing={dx!r}", "render.enabled=false"])


def child(
    case: str, n: int, threads: int, arch: str, blocks: int, block_steps: int, render: bool
) -> dict:
    """Measure one case in this process (called in a subprocess)."""
    import resource

    import taichi as ti

    from snake_taichi.physics import backend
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


def run_alternating(n: int, threads: int, arch: str, quick: bool, checkpoint: Path) -> dict:
    """:func:`alternating` in a child process."""
    blocks, steps = (2, 5) if quick else (9, 40)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "BENCH_CHECKPOINT": str(checkpoint)}
    args = ["--child-alternating", n, threads, arch, blocks, steps]
    return child_json(args, env, f"alternating n={n}")


def child_json(args: list, env: dict[str, str], what: str) -> dict:
    """``python -m bench ARGS`` in a child process, and the JSON of its last line."""
    cmd = [sys.executable, "-m", "bench", *map(str, args)]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    if out.returncode != 0:
        raise RuntimeError(f"{what}: {out.stderr.strip().splitlines()[-1:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def alternating_lines(results: list[dict]) -> list[str]:
    """The block-for-block ratios, one line per thread count."""
    return [
        f"\nswimming snake / dam break, block for block in one process at {a['threads']} "
        f"thread(s): {a['ratio']:.2f} per fluid particle-step (median of {a['pairs']} pairs "
        f"of {a['block_steps']}-step blocks, {a['ratio_range'][0]:.2f} to "
        f"{a['ratio_range'][1]:.2f}; {a['ms_per_step'][SWIMMING]:.2f} against "
        f"{a['ms_per_step']['dam_break']:.2f} ms/step at N = {a['n_fluid'][SWIMMING]} and "
        f"{a['n_fluid']['dam_break']}; issue 23 asks for at most 1.25)"
        for a in results
    ]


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


def reference_ms(reps: int = 5) -> float:
    """A fixed single-thread workload, min of ``reps`` runs, ms: 400 numpy f32
    multiply-adds over 256k values (2 MB with their output, about one core's L2).

    The development machines' speed moves up to 2.5 times from hour to hour. Timed
    before and after the cases, this puts tables from different hours or machines
    side by side: lower is faster. A coarse gauge: over two quiet minutes of one
    slow hour its minimum read 42.8 to 56.5 ms (bench/README.md).
    """
    import numpy as np

    a = np.linspace(0.0, 1.0, 1 << 18, dtype=np.float32)
    b = np.empty_like(a)
    best = math.inf
    for _ in range(reps):
        t = time.perf_counter()
        for _ in range(200):
            np.multiply(a, np.float32(0.999), out=b)
            np.add(b, np.float32(0.001), out=a)
        best = min(best, time.perf_counter() - t)
    return 1e3 * best


def machine(before: float, after: float) -> dict[str, Any]:
    """The CPU, its core count and the reference workload's ms around the run."""
    cpu = platform.processor() or platform.machine()
    info = Path("/proc/cpuinfo")
    if info.exists():
        names = [
            ln.split(":", 1)[1].strip()
            for ln in info.read_text().splitlines()
            if ln.startswith("model name")
        ]
        cpu = names[0] if names else cpu
    # the kernels' compile mode (SNAKE_TAICHI_COMPILE): "fast" steps are 10-30% slower
    mode = backend.compile_mode()
    awake = keep_awake.requested() and keep_awake.supported()
    return {"cpu": cpu, "cpus": os.cpu_count(), "reference_ms": [before, after], "compile": mode,
            "keep_awake": awake}  # fmt: skip


def swimming_checkpoint(n: int, quick: bool) -> Path:
    """The HD snake's checkpoint after SWIM_S seconds at about ``n`` fluid particles,
    made once (by the command line, in renders/bench-checkpoints) and kept. Its folder
    is named by a hash of the resolved scene, so that a retuned preset swims anew
    instead of restarting from the old one's state."""
    import hashlib

    from snake_taichi.config import dump_scene

    seconds = SWIM_S[quick]
    scene = scene_for(SWIMMING, n)
    digest = hashlib.sha1(dump_scene(scene).encode()).hexdigest()[:10]
    folder = CHECKPOINTS / f"sea_snake_hd-n{n}-t{seconds:g}-{digest}"
    path = folder / "checkpoint.npz"
    if path.exists():
        return path
    print(f"bench: swimming {seconds:g} s of sea_snake_hd at N={n} for the checkpoint", flush=True)
    if folder.exists():
        import shutil

        shutil.rmtree(folder)  # a swim cut short
    cmd = [sys.executable, "-m", "snake_taichi", "run", "sea_snake_hd", "--no-render",
           "--set", f"fluid.spacing={scene.fluid.spacing!r}", "--duration", str(seconds),
           "--out", str(folder)]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    if res.returncode != 0:
        raise RuntimeError(f"the swim to the checkpoint failed: {res.stderr[-500:]}")
    return path


def run_child(
    case: str,
    n: int,
    threads: int,
    arch: str,
    blocks: int,
    block_steps: int,
    render: bool,
    cache: str,
    checkpoint: Path | None = None,
) -> dict:
    env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": cache, "PYTHONPATH": str(ROOT)}
    if checkpoint is not None:
        env["BENCH_CHECKPOINT"] = str(checkpoint)
    args = ["--child", case, n, threads, arch, blocks, block_steps, "1" if render else "0"]
    return child_json(args, env, f"{case} n={n}")


# the reference probe (../shared/perf-probe, not part of the product): its two variants
# as its README runs them, at the bench's sizes and thread counts, in the same run
PROBE = ROOT.parent / "shared" / "perf-probe" / "wcsph_probe.py"
PROBE_VARIANTS = {
    "sortc": ["--variant", "sortc", "--onediv", "--rx", "2", "--ry", "1"],
    "sort": ["--variant", "sort", "--branchy"],
}


def parse_probe(stdout: str) -> float:
    """The probe's figure to compare: ``median_blk`` of its RESULT line, particle-steps/s."""
    line = next(ln for ln in stdout.splitlines() if ln.startswith("RESULT"))
    field = next(f for f in line.split() if f.startswith("median_blk="))
    return float(field.split("=", 1)[1])


def run_probe(path: Path, variant: str, n: int, threads: int, steps: int = 150) -> dict:
    """One probe run in a child process: its fluid particle-steps per second."""
    cmd = [sys.executable, str(path), "--n", str(n), "--steps", str(steps), "--warm", "3"]
    cmd += [*PROBE_VARIANTS[variant], "--threads", str(threads)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    if out.returncode != 0:
        raise RuntimeError(f"probe {variant} n={n}: {out.stderr.strip().splitlines()[-1:]}")
    return {
        "variant": variant,
        "n": n,
        "threads": threads,
        "particle_steps_per_s": parse_probe(out.stdout),
    }


def probe_markdown(probes: list[dict], rows: list[dict]) -> str:
    """The probe's rows, each beside the dam break of the same size and thread count."""
    lines = [
        "| probe variant | N fluid | threads | Mparticle-steps/s | dam_break / probe |",
        "|---|---|---|---|---|",
    ]
    for p in probes:
        dams = [r for r in rows if r["case"] == "dam_break" and r["threads"] == p["threads"]]
        dam = min(dams, key=lambda r: abs(r["n_fluid"] - p["n"]), default=None)
        ratio = f"{dam['particle_steps_per_s'] / p['particle_steps_per_s']:.2f}" if dam else "-"
        lines.append(
            f"| {p['variant']} | {p['n']} | {p['threads']} | "
            f"{p['particle_steps_per_s'] / 1e6:.2f} | {ratio} |"
        )
    return "\n".join(lines) + "\n"


def case_ratios(rows: list[dict]) -> list[str]:
    """The swimming snake's and the 3D cases' cost per fluid particle-step over the
    2D dam break's (the nearest size, the same threads, the same run); issue 23 asks
    for at most 1.25 for the swimmer."""
    out = []
    for r in (r for r in rows if r["case"] == SWIMMING or r["case"] in THREE_D):
        same = [d for d in rows if d["case"] == "dam_break" and d["threads"] == r["threads"]]
        if not same:
            continue
        d = min(same, key=lambda d: abs(math.log(d["n_fluid"] / r["n_fluid"])))
        ratio = d["particle_steps_per_s"] / r["particle_steps_per_s"]
        what = "swimming snake" if r["case"] == SWIMMING else THREE_D[r["case"]]
        line = (
            f"\n{what} / dam break, cost per fluid particle-step at {r['threads']} "
            f"thread(s): {ratio:.2f} (N = {r['n_fluid']} against {d['n_fluid']}"
        )
        if r["case"] == SWIMMING:
            line += (
                f"; the snake rebuilds its lists every {r['rebuild_every'] or float('nan'):.1f}"
                f" steps, the dam break every {d['rebuild_every'] or float('nan'):.1f}"
            )
        out.append(line + ")")
    return out


def render_ratio(row: dict) -> float:
    """The picture over GGUI's floor: the median of side-by-side pairs (a bench.json
    from before them: the ratio of the medians)."""
    return row.get("render_ratio") or row["render_draw_ms"] / row["render_floor_ms"]


def markdown(rows: list[dict], host: dict[str, Any]) -> str:
    head = (
        "| case | N fluid | threads | Mparticle-steps/s | ms/step | rebuild (every) | density "
        "| forces | bodies | other | cold / warm compile s | peak MB | B/particle | render ms |"
    )
    lines = [head, "|" + "---|" * 14]
    for r in rows:
        s = r["stages_ms"]
        other = s["kick_drift"] + s["kick_checks"]
        render = f"{r['render_ms_per_frame']:.1f}" if r["render_ms_per_frame"] else "-"
        every = f"{r['rebuild_every']:.0f}" if r["rebuild_every"] else "-"
        lines.append(
            f"| {r['case']} | {r['n_fluid']} | {r['threads']} | "
            f"{r['particle_steps_per_s'] / 1e6:.2f} | {r['ms_per_step']:.2f} | "
            f"{s['neighbour_grid']:.2f} ({every}) | {s['density']:.2f} | {s['forces']:.2f} | "
            f"{s['bodies']:.2f} | {other:.2f} | {r['cold_compile_s']:.1f} / "
            f"{r['warm_compile_s']:.1f} | {r['peak_rss_mb']:.0f} | "
            f"{r['bytes_per_particle']:.0f} | {render} |"
        )
    lines += case_ratios(rows)
    for r in rows:
        if r.get("render_draw_ms") and r.get("render_floor_ms"):
            lines.append(
                f"\n{r['case']} at N = {r['n_fluid']}: a 1280 x 720 picture costs "
                f"{r['render_draw_ms']:.1f} ms against GGUI's floor of "
                f"{r['render_floor_ms']:.1f} ms ({render_ratio(r):.2f} times, the median of "
                f"pairs taken side by side; issue 23 asks for at most 2), "
                f"{r['render_ms_per_frame']:.1f} ms with PNG and H.264"
            )
    before, after = host["reference_ms"]
    lines += [
        "",
        f"{host['cpu']}, {host['cpus']} CPUs; reference workload {before:.1f} ms before "
        f"and {after:.1f} ms after the cases (`bench.reference_ms`; lower is faster); "
        f"kernels compiled `{host['compile']}`; keep-awake "
        f"{'on' if host.get('keep_awake') else 'off'} (`{keep_awake.SWITCH}`)",
    ]
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100)
    for case in CASES:
        for threads in sorted({r["threads"] for r in rows}):
            sel = [r for r in rows if r["case"] == case and r["threads"] == threads]
            if sel:
                ax.loglog(
                    [r["n_fluid"] for r in sel],
                    [1e9 / r["particle_steps_per_s"] for r in sel],
                    "o-",
                    label=f"{case}, {threads} thread(s)",
                )
    ax.set_xlabel("fluid particles N")
    ax.set_ylabel("ns per fluid particle-step")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--child":
        case, n, threads, arch, blocks, steps, render = argv[1:8]
        res = child(case, int(n), int(threads), arch, int(blocks), int(steps), render == "1")
        print(json.dumps(res))
        return 0
    if argv and argv[0] == "--child-alternating":
        n, threads, arch, blocks, steps = argv[1:6]
        print(json.dumps(alternating(int(n), int(threads), arch, int(blocks), int(steps))))
        return 0
    p = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--arch", default="cpu")
    p.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    p.add_argument("--quick", action="store_true", help="one tiny size, few steps (CI)")
    p.add_argument("--out", default=str(ROOT / "bench" / "results"))
    p.add_argument(
        "--probe",
        default=None,
        help="the reference probe's script (default: ../shared/perf-probe/wcsph_probe.py "
        "when present; not with --quick unless given)",
    )
    p.add_argument("--no-probe", action="store_true", help="leave the probe's rows out")
    p.add_argument(
        "--main-job", action="store_true", help="time make run's main job whole, and only it"
    )
    p.add_argument(
        "--main-set", action="append", default=[], metavar="KEY=VALUE", help="--set for it"
    )
    args = p.parse_args(argv)
    if args.main_job:
        return record_main_job(Path(args.out), args.main_set)
    probe = Path(args.probe) if args.probe else (None if args.quick else PROBE)
    if args.no_probe or (probe is not None and not probe.exists()):
        probe = None
    if args.quick:
        args.threads = [1]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plan = [(case, n) for case in args.cases for n in ([QUICK[case]] if args.quick else args.sizes)]
    plan = [(case, n) for case, n in plan if n <= MAX_N.get(case, n)]
    for case, n in plan:  # every size a case allows, before any run starts
        try:
            scene_for(case, n)
        except ConfigError as err:
            print(f"bench: {case} at {n} fluid particles: {err.key}: {err.detail}", file=sys.stderr)
            return 2
    rows, probes = [], []
    # with SNAKE_TAICHI_KEEP_AWAKE=1 the CPUs stay awake for the probe as for the cases
    # (which start their own spinners), so that the two compare under one condition
    keep_awake.start(0)
    before = reference_ms()
    for case, n in plan:
        blocks, steps = (3, 5) if args.quick else ((3, 5) if n >= 1_000_000 else (5, 20))
        start = swimming_checkpoint(n, args.quick) if case == SWIMMING else None
        for threads in args.threads:
            with tempfile.TemporaryDirectory() as cache:
                cold = run_child(case, n, threads, args.arch, 1, 1, False, cache, start)
                res = run_child(
                    case,
                    n,
                    threads,
                    args.arch,
                    blocks,
                    steps,
                    threads == args.threads[-1],
                    cache,
                    start,
                )
            res["cold_compile_s"] = cold["compile_s"]
            res["warm_compile_s"] = res.pop("compile_s")
            rows.append(res)
            if probe is not None and case == "dam_break":  # the same size, the same minute
                probe_steps = 20 if args.quick else 150
                probes += [run_probe(probe, v, n, threads, probe_steps) for v in PROBE_VARIANTS]
            print(
                f"{case:13s} N={res['n_fluid']:8d} threads={threads}: "
                f"{res['particle_steps_per_s'] / 1e6:6.2f} M particle-steps/s, "
                f"{res['ms_per_step']:8.2f} ms/step, "
                f"warm start {res['warm_compile_s']:.1f} s",
                flush=True,
            )
    pairs = []
    if "dam_break" in args.cases:  # the swimmer's ratio, block for block (issue 23, target 3)
        for n in (n for case, n in plan if case == SWIMMING):
            start = swimming_checkpoint(n, args.quick)
            pairs += [run_alternating(n, t, args.arch, args.quick, start) for t in args.threads]
    host = machine(before, reference_ms())
    data = {"rows": rows, "probe": probes, "alternating": pairs, "fields": FIELDS, "machine": host}
    table = markdown(rows, host) + "".join(line + "\n" for line in alternating_lines(pairs))
    table += "\n" + probe_markdown(probes, rows) if probes else ""
    (out / "bench.json").write_text(json.dumps(data, indent=1))
    (out / "bench.md").write_text(table)
    plot(rows, out / "scaling.png")
    print(table)
    return 0


def record_main_job(out: Path, sets: list[str]) -> int:
    """``--main-job``: the main job's row, between two reference workloads, into
    ``main_job.json`` and ``main_job.md``."""
    before = reference_ms()
    row = main_job.run_main_job(out, sets)
    host = machine(before, reference_ms())
    (out / "main_job.json").write_text(json.dumps({"row": row, "machine": host}, indent=1))
    line = main_job.markdown(row)
    ref = host["reference_ms"]
    line += f"reference workload {ref[0]:.1f} / {ref[1]:.1f} ms, {host['cpu']}\n"
    (out / "main_job.md").write_text(line)
    print(line, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
