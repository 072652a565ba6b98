"""Taichi initialisation: the only place that calls ``ti.init``."""

from __future__ import annotations

import gc
import os

from ..errors import ConfigError

ARCHES = ("cpu", "gpu", "cuda", "vulkan", "metal", "opengl")
OFFLINE_CACHE_BYTES = 1 << 30  # the offline cache's cap (Taichi's default: 100 MB)
# "fast": compile without Taichi's advanced IR optimisation, 2.5 to 3 times sooner
# (sea_snake_3d's first kernels: 9.0 s against 23.9 s cold) for 10-30% slower steps;
# for short runs and the test suite. "full" (the default) for everything else.
COMPILE_SWITCH = "SNAKE_TAICHI_COMPILE"
COMPILE_MODES = ("full", "fast")

_state: dict[str, object] = {}


def init(arch: str = "cpu", threads: int = 0, debug: bool = False) -> None:
    """Initialise Taichi once per process (f32 state, offline cache on).

    Calling again with different settings re-initialises Taichi, which frees every
    field allocated before; tests use this to start each case clean.
    """
    import taichi as ti

    from . import blocks, frontend, keep_awake, pinning

    if arch not in ARCHES:
        raise ValueError(f"unknown arch {arch!r}; allowed: {', '.join(ARCHES)}")
    mode = compile_mode()
    key = (arch, threads, debug, mode)
    if _state.get("key") == key:
        return
    kwargs: dict[str, object] = dict(
        arch=getattr(ti, arch),
        default_fp=ti.f32,
        default_ip=ti.i32,
        offline_cache=True,
        # Taichi's default cap, 100 MB with least-recently-used eviction, is smaller
        # than the kernels of the presets and the test suite together: they evicted
        # each other, and every start compiled again
        offline_cache_max_size_of_files=OFFLINE_CACHE_BYTES,
        debug=debug,
        log_level=ti.WARN,
        advanced_optimization=mode == "full",
    )
    if threads > 0:
        kwargs["cpu_max_num_threads"] = threads
    if _state:  # ti.init resets the program in use: free its garbage first (see reset)
        gc.collect()
    ti.init(**kwargs)
    frontend.memoise()
    _state["key"] = key
    if arch == "cpu":
        keep_awake.start(threads)  # SNAKE_TAICHI_KEEP_AWAKE=1 only
        pinning.pin_workers(blocks.threads())  # where the run takes every CPU


def compile_mode() -> str:
    """The compile mode that ``SNAKE_TAICHI_COMPILE`` asks for (``full`` when unset)."""
    mode = os.environ.get(COMPILE_SWITCH, "full") or "full"
    if mode not in COMPILE_MODES:
        allowed = ", ".join(COMPILE_MODES)
        raise ConfigError("environment", COMPILE_SWITCH, f"{mode!r} is not one of {allowed}")
    return mode


def reset() -> None:
    """Forget the current initialisation so the next :func:`init` starts afresh."""
    import taichi as ti
    from taichi.lang import impl

    from . import pinning

    _state.clear()
    pinning.forget()
    if impl.get_runtime().prog is None:  # nothing initialised since the last reset
        return
    # Fields and kernels left in reference cycles are freed by the cyclic collector,
    # whenever it next runs: after ti.reset their finalisers reach a destroyed
    # program, and one such collection, set off by a later field's allocation,
    # crashed a test worker with a segfault (taichi-dev/taichi#4468: a field used
    # after reset). Collected here, they go while their program still exists.
    gc.collect()
    ti.reset()
