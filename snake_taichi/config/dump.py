"""Writing a resolved scene back as TOML (every key, defaults included)."""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from .schema import Scene
from .values import join_key


def format_value(value: Any) -> str:
    """A value as TOML writes it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _emit(obj: Any, path: str, lines: list[str], header: str) -> None:
    if header:
        lines.append("")
        lines.append(header)
    tables = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            tables.append((f.name, value, False))
        elif isinstance(value, tuple) and value and dataclasses.is_dataclass(value[0]):
            tables.append((f.name, value, True))
        elif value != ():  # empty only as a default (TOML input needs a number or a table)
            lines.append(f"{f.name} = {format_value(value)}")
    for name, value, is_array in tables:
        sub = join_key(path, name)
        if is_array:
            for item in value:
                _emit(item, sub, lines, f"[[{sub}]]")
        else:
            _emit(value, sub, lines, f"[{sub}]")


def dump_scene(scene: Scene) -> str:
    """The resolved scene as TOML; loading it again gives an equal :class:`Scene`."""
    lines: list[str] = ["# Resolved snake_taichi scene: every key, defaults included."]
    _emit(scene, "", lines, "")
    return "\n".join(lines) + "\n"
