"""How Taichi 1.7 splits a CPU range-for among its threads, and the loop shapes that follow.

Taichi's CPU code generation (``make_cpu_multithreaded_range_for``) cuts a top-level
range-for into exactly ``cpu_max_num_threads`` blocks of consecutive iterations, each
at least ``CPU_CHUNK`` long. A loop of fewer than ``CPU_CHUNK`` iterations therefore
runs on one thread, yet still wakes the others and waits for them, which on the
project's 2-core virtual machines costs about as much as a short loop itself
(``docs/performance.md``, "The machine's halted CPUs").
"""

import math

import taichi as ti

CPU_CHUNK = 512  # Taichi 1.7's cpu_per_worker_min_block_dim: iterations per block, at least
MIN_REDUCE_BLOCK = 32  # particles per block of a reduction, at least (fewer atomics)


def on_cpu() -> bool:
    """Whether Taichi runs on the CPU."""
    return ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64)


def threads() -> int:
    """The CPU threads Taichi splits a range-for among."""
    return max(1, ti.lang.impl.current_cfg().cpu_max_num_threads)


def serial_loop(n: int) -> bool:
    """Whether a range-for over n iterations should run serially: on the CPU it would
    run on one thread anyway (n < CPU_CHUNK), so serial saves the wake-up and the wait."""
    return on_cpu() and n < CPU_CHUNK


def reduce_blocks(n: int) -> tuple[int, int]:
    """(count, size): blocks of ``size`` consecutive particles, ``count`` of them, that
    share n particles among the CPU threads (each thread's CPU_CHUNK blocks hold its
    share). For reductions whose result does not depend on the grouping (max, counts)."""
    size = max(math.ceil(n / (threads() * CPU_CHUNK)), MIN_REDUCE_BLOCK)
    return max(math.ceil(n / size), 1), size
