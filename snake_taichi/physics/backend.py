"""Taichi initialisation: the only place that calls ``ti.init``."""

from __future__ import annotations

import gc

ARCHES = ("cpu", "gpu", "cuda", "vulkan", "metal", "opengl")
OFFLINE_CACHE_BYTES = 1 << 30  # the offline cache's cap (Taichi's default: 100 MB)

_state: dict[str, object] = {}


def init(arch: str = "cpu", threads: int = 0, debug: bool = False) -> None:
    """Initialise Taichi once per process (f32 state, offline cache on).

    Calling again with different settings re-initialises Taichi, which frees every
    field allocated before; tests use this to start each case clean.
    """
    import taichi as ti

    from . import frontend

    if arch not in ARCHES:
        raise ValueError(f"unknown arch {arch!r}; allowed: {', '.join(ARCHES)}")
    key = (arch, threads, debug)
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
    )
    if threads > 0:
        kwargs["cpu_max_num_threads"] = threads
    if _state:  # ti.init resets the program in use: free its garbage first (see reset)
        gc.collect()
    ti.init(**kwargs)
    frontend.memoise()
    _state["key"] = key


def reset() -> None:
    """Forget the current initialisation so the next :func:`init` starts afresh."""
    import taichi as ti

    _state.clear()
    # Fields and kernels left in reference cycles are freed by the cyclic collector,
    # whenever it next runs: after ti.reset their finalisers reach a destroyed
    # program, and one such collection, set off by a later field's allocation,
    # crashed a test worker with a segfault (taichi-dev/taichi#4468: a field used
    # after reset). Collected here, they go while their program still exists.
    gc.collect()
    ti.reset()
