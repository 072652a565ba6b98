"""The bench's tables and plot, and the machine they were measured on."""

import math
import os
import platform
import time
from pathlib import Path
from typing import Any

from bench.cases import CASES, SWIMMING, THREE_D
from snake_taichi.physics import backend, keep_awake, pinning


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
    lines += ["", machine_line(host)]
    return "\n".join(lines) + "\n"


def machine_line(host: dict[str, Any]) -> str:
    """The tables' last line: the machine, its reference workload around the run, the
    compile mode, keep-awake and the CPUs' idle driver."""
    before, after = host["reference_ms"]
    return (
        f"{host['cpu']}, {host['cpus']} CPUs; reference workload {before:.1f} ms before "
        f"and {after:.1f} ms after the cases (`bench.reference_ms`; lower is faster); "
        f"kernels compiled `{host['compile']}`; {pin_words(host)}; {awake_words(host)}"
    )


def pin_words(host: dict[str, Any]) -> str:
    """The machine line's words for the workers' pinning (physics/pinning.py)."""
    on = host.get("pin_workers", False)
    how = "one to a CPU where a case takes every CPU" if on else "off"
    return f"workers pinned {how} (`{pinning.SWITCH}`)"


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
    awake = keep_awake.active() or False  # how the CPUs were kept awake, if they were
    return {"cpu": cpu, "cpus": os.cpu_count(), "reference_ms": [before, after], "compile": mode,
            "keep_awake": awake, "cpu_idle": cpu_idle(),
            "pin_workers": pinning.requested()}  # fmt: skip


def awake_words(host: dict[str, Any]) -> str:
    """The machine line's words for keep-awake and the CPUs' idle driver."""
    how = host.get("keep_awake")  # how they were kept awake (keep_awake.active), or False
    state = f"on ({how})" if how else "off"
    idle = host.get("cpu_idle")
    return f"keep-awake {state} (`{keep_awake.SWITCH}`)" + (f"; CPU idle: {idle}" if idle else "")


def cpu_idle() -> str:
    """The CPUs' idle driver and, for haltpoll, how long an idle CPU polls before it
    halts (0 on the project's virtual machines: a woken worker waits on the host)."""
    base = Path("/sys/devices/system/cpu/cpuidle")
    try:
        driver = (base / "current_driver").read_text().strip()
    except OSError:
        return "unknown"
    poll = Path("/sys/module/haltpoll/parameters/guest_halt_poll_ns")
    if driver == "haltpoll" and poll.exists():
        return f"haltpoll, guest_halt_poll_ns {poll.read_text().strip()}"
    return driver
