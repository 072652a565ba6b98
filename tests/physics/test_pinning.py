"""Taichi's CPU workers pinned one to a CPU where the run takes every CPU
(physics/pinning.py): found by what they do, each on a CPU of its own, left alone
when asked or when the run takes fewer CPUs, and the physics the same bit for bit."""

import os
import sys

import numpy as np
import pytest
from conftest import preset

from snake_taichi.physics import backend, pinning
from snake_taichi.physics.model import Simulation

CPUS = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux") or len(CPUS) < 2, reason="Linux, 2 CPUs or more"
)


def _affinity(tid: int) -> set[int] | None:
    """The CPUs thread ``tid`` may run on; None once it has ended (Taichi starts a
    thread at ti.init that ends 10 to 30 ms later)."""
    try:
        return os.sched_getaffinity(tid)
    except ProcessLookupError:
        return None


def _init_pinned(threads: int) -> list[int]:
    """Initialise Taichi on ``threads`` threads and return the pinned workers, trying
    up to 3 initialisations: on a loaded machine (the suite's other worker) a probe's
    workers may not meet in any of a try's probes, and the run then goes unpinned."""
    for _ in range(3):
        backend.reset()
        backend.init("cpu", threads)
        if pinning.pinned():
            break
    return pinning.pinned()


def test_every_worker_gets_a_cpu_of_its_own_when_the_run_takes_them_all(monkeypatch) -> None:
    # finding exactly as many workers as threads is what notices a changed thread pool
    monkeypatch.delenv(pinning.SWITCH, raising=False)
    workers = _init_pinned(len(CPUS))
    assert len(workers) == len(CPUS)
    assert all(tid != os.getpid() for tid in workers)
    assert sorted(cpu for tid in workers for cpu in _affinity(tid)) == CPUS
    assert all(len(_affinity(tid)) == 1 for tid in workers)


@pytest.mark.parametrize("why", ["switch off", "fewer threads than CPUs"])
def test_workers_are_left_alone(monkeypatch, why: str) -> None:
    if why == "switch off":
        monkeypatch.setenv(pinning.SWITCH, "0")
        threads = len(CPUS)
    else:
        monkeypatch.delenv(pinning.SWITCH, raising=False)
        threads = len(CPUS) - 1
    backend.reset()
    backend.init("cpu", threads)
    assert pinning.pinned() == []
    others = [int(t) for t in os.listdir("/proc/self/task") if int(t) != os.getpid()]
    assert all(_affinity(tid) in (set(CPUS), None) for tid in others)  # as the process's


def test_pinning_leaves_the_physics_as_it_was(monkeypatch) -> None:
    """The sums do not depend on the CPU a worker runs on: the HD snake coarsened,
    40 steps on every CPU pinned and not, gives the same bits."""
    scene = preset("sea_snake_hd", fluid__spacing=0.02, render__enabled=False)
    out = []
    for switch in ("1", "0"):
        monkeypatch.setenv(pinning.SWITCH, switch)
        assert len(_init_pinned(len(CPUS))) == (len(CPUS) if switch == "1" else 0)
        sim = Simulation(scene, threads=len(CPUS))  # the same initialisation: kept
        assert len(pinning.pinned()) == (len(CPUS) if switch == "1" else 0)
        for _ in range(40):
            sim.step()
        out.append((sim.positions(), sim.velocities(), sim.metaballs()["X"]))
    for a, b in zip(*out, strict=True):
        np.testing.assert_array_equal(a, b)
