"""Scenes as typed, validated values; never imports Taichi.

``schema`` holds every key with its default, unit and allowed range; ``load`` reads a
TOML file or a preset name and applies ``--set`` overrides; ``checks`` validates keys
against each other; ``dump`` writes a resolved scene back; ``presets`` finds the
scenes shipped with the package; ``derived`` computes h, c0, the particle mass and
the other numbers the solver shares; ``chain`` gives a chain's rest geometry.
"""

from ..errors import ConfigError
from .derived import Derived, derive
from .dump import dump_scene
from .load import apply_override, load_scene, parse_override, read_toml, scene_from_dict
from .presets import preset_names, resolve_scene
from .schema import Scene

__all__ = [
    "ConfigError",
    "Derived",
    "Scene",
    "apply_override",
    "derive",
    "dump_scene",
    "load_scene",
    "parse_override",
    "preset_names",
    "read_toml",
    "resolve_scene",
    "scene_from_dict",
]
