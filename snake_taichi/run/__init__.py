"""Runs: a :class:`~snake_taichi.physics.model.Simulation` with writers on schedules.

``runner`` is the run loop with its checks and signals; ``writers`` the run folder,
CSV and JSON; ``checkpoint`` exact restarts; ``swim`` the swimmer's metrics;
``validation`` the probes compared with published data; ``convergence`` the
``validate`` command; ``export`` PLY files for ParaView.
"""

import sys
import types
from typing import Any


class _RunPackage(types.ModuleType):
    """This package, callable: ``snake_taichi.run(scene, ...)`` is :func:`.api.run`
    (a function of that name in the top package would be replaced by this package as
    soon as one of its modules is imported)."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        from .api import run

        return run(*args, **kwargs)


sys.modules[__name__].__class__ = _RunPackage
