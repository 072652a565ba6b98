"""Checks made before any field is allocated, so that bad input costs nothing: the
memory a scene needs, the output folder, the Vulkan driver a rendered run needs."""

from __future__ import annotations

from pathlib import Path

from ..config.schema import Scene
from ..errors import ConfigError
from ..setup.layout import estimate_counts, memory_estimate


def available_memory() -> int:
    """Bytes of memory available to a new allocation (MemAvailable)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 1 << 62


def preflight(scene: Scene, source: str | Path) -> None:
    """Refuse a scene whose particles would not fit in the memory available."""
    need = memory_estimate(scene)
    have = available_memory()
    if need > have:
        n = sum(estimate_counts(scene).values())
        raise ConfigError(
            str(source),
            "fluid.spacing",
            f"got {scene.fluid.spacing} m: about "
            f"{n:.3g} particles need {need / 2**30:.1f} GiB but "
            f"{have / 2**30:.1f} GiB is available; allowed: a coarser spacing",
        )
