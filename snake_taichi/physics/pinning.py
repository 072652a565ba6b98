"""Taichi's CPU workers pinned one to a CPU, where a run takes every CPU.

Taichi 1.7's thread pool starts ``cpu_max_num_threads`` worker threads at ``ti.init``
and wakes them at every parallel pass. On the project's 2-core Linux machines the
scheduler often leaves both workers on one CPU, where they take turns: the 10k dam
break's pair sweeps on 2 threads took 0.93 to 1.19 ms on average (Taichi's kernel
profiler, 200 steps), no faster than on 1 thread, and 0.43 to 0.56 ms with each
worker pinned to a CPU of its own; whole steps 1.6 to 2.0 ms pinned against 2.7 to
3.2 ms not, and at 100k 10.2 to 12.5 ms against 11.4 to 19.4 ms (2026-12-25,
``docs/performance.md``).

So where the run's threads are as many as the CPUs the process may use (it takes
the machine; with fewer, several runs may share it, and pinning each run's first
worker to the first CPU would pile them up), :func:`pin_workers` finds the workers
and gives each its own CPU. It finds them by what they do, not by how Taichi makes
them: a probe kernel runs one block a worker, the blocks meeting at a barrier so
that every worker takes one, and the threads whose CPU time grew by the probe's
work are the workers. Where it finds another number of them than the threads asked
for (another Taichi's pool), it pins nothing. ``SNAKE_TAICHI_PIN_THREADS=0`` leaves
the threads where the scheduler puts them. The sums do not depend on which CPU
runs them: a run's results are the same bit for bit. Linux only.
"""

import os
import sys
import time

import taichi as ti

from .blocks import CPU_CHUNK

SWITCH = "SNAKE_TAICHI_PIN_THREADS"
PROBE_WORK = 400_000  # iterations of the probe's busy loop a block: about 1 ms
BARRIER_SPINS = 5_000_000  # the most a probe block waits for the others (~0.05 s)
GREW_NS = 300_000  # CPU time a worker gains from the probe, at least
PROBES = 12  # probes at most (find_workers)
RETRY_S = 0.01  # s between probes

_pinned: list[int] = []  # the thread ids pinned by the last pin_workers


def requested() -> bool:
    """Whether ``SNAKE_TAICHI_PIN_THREADS`` leaves pinning on (the default)."""
    return os.environ.get(SWITCH, "").strip().lower() not in ("0", "false", "no", "off")


def pinned() -> list[int]:
    """The thread ids that :func:`pin_workers` pinned (empty: none)."""
    return list(_pinned)


def forget() -> None:
    """The program whose workers were pinned is gone (``backend.reset``)."""
    _pinned.clear()


def pin_workers(threads: int) -> int:
    """Pin the current Taichi CPU program's ``threads`` workers one to a CPU when the
    run takes every CPU the process may use; returns how many were pinned."""
    _pinned.clear()
    if not requested() or not sys.platform.startswith("linux"):
        return 0
    cpus = sorted(os.sched_getaffinity(0))
    if threads < 2 or threads != len(cpus):
        return 0
    workers = find_workers(threads)
    if len(workers) != threads:
        return 0
    try:
        for tid, cpu in zip(workers, cpus, strict=True):
            os.sched_setaffinity(tid, {cpu})
    except OSError:  # a thread gone, or not ours to move
        return 0
    _pinned.extend(workers)
    return len(workers)


def find_workers(threads: int) -> list[int]:
    """The thread ids of the pool's workers: those whose CPU time grows by the probe's
    work, one probe block each (the main thread aside), the same threads in two probes
    in a row. A probe is taken again, up to PROBES times RETRY_S apart: just after
    ``ti.init`` a thread of Taichi's runs for 10 to 30 ms and then ends (seen in 5 of
    6 re-initialisations), and a worker woken late may miss a probe. Empty if no two
    probes agreed."""
    arrived = ti.ndarray(ti.i32, 1)  # an argument, not a field: one compiled kernel
    _probe_kernel(0, arrived)  # compiled (on other threads too) before the count
    ti.sync()
    grew: set[int] = set()
    for attempt in range(PROBES):
        if attempt:
            time.sleep(RETRY_S)
        arrived.fill(0)
        before = _cpu_times()
        _probe_kernel(threads, arrived)
        ti.sync()
        after = _cpu_times()
        last, grew = grew, {t for t, ns in after.items() if ns - before.get(t, ns) >= GREW_NS}
        grew.discard(os.getpid())
        if len(grew) == threads and grew == last:  # two probes in a row agree
            return sorted(grew)
    return []


def _cpu_times() -> dict[int, int]:
    """ns each of this process's threads has run (``/proc/self/task/T/schedstat``)."""
    out = {}
    for name in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{name}/schedstat") as f:
                out[int(name)] = int(f.read().split()[0])
        except (OSError, ValueError, IndexError):  # a thread just ended
            pass
    return out


@ti.kernel
def _probe_kernel(threads: ti.i32, arrived: ti.types.ndarray(ti.i32, ndim=1)) -> ti.f32:
    # one block of CPU_CHUNK iterations a worker (physics/blocks.py); each block's
    # first iteration waits until every block has started, then works ~1 ms
    total = 0.0
    for q in range(threads * CPU_CHUNK):
        if q % CPU_CHUNK == 0:
            ti.atomic_add(arrived[0], 1)
            spins = 0
            while ti.atomic_or(arrived[0], 0) < threads and spins < BARRIER_SPINS:
                spins += 1
            s = 0.0
            for k in range(PROBE_WORK):
                s = s * 0.999999 + ti.cast(k & 7, ti.f32)
            total += s
    return total
