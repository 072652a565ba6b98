"""snake_taichi: SPH simulation of undulatory swimmers (metaball sea snakes) in Taichi.

Importing the package initialises nothing: Taichi starts when a :class:`Simulation`
is built (or :func:`snake_taichi.backend.init` is called).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .config import ConfigError, dump_scene, load_scene
from .schema import Scene

if TYPE_CHECKING:
    from .simulation import Simulation

__all__ = ["ConfigError", "Scene", "Simulation", "dump_scene", "load_scene"]
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    if name == "Simulation":  # imports taichi only when asked for
        from .simulation import Simulation

        return Simulation
    raise AttributeError(name)
