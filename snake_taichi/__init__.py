"""snake_taichi: SPH simulation of undulatory swimmers (metaball sea snakes) in Taichi.

The package is layered; each layer imports only those below it:
``apps`` (command line, live window) > ``run`` (run loop, writers, metrics) >
``render`` (frames, video, plots) > ``physics`` (the Taichi solver) > ``setup``
(the initial layout, numpy) > ``config`` (scenes, validation, derived numbers).

Importing the package initialises nothing: Taichi starts when a :class:`Simulation`
is built (or :func:`snake_taichi.physics.backend.init` is called).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .config import dump_scene, load_scene
from .config.schema import Scene
from .errors import ConfigError, SimulationError

if TYPE_CHECKING:
    from .physics.model import Simulation

__all__ = ["ConfigError", "Scene", "Simulation", "SimulationError", "dump_scene", "load_scene"]
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    if name == "Simulation":  # imports taichi only when asked for
        from .physics.model import Simulation

        return Simulation
    raise AttributeError(name)
