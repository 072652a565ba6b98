"""Loading a scene: TOML (a file or a preset name), ``--set`` overrides, typed build.

Every error is a :class:`ConfigError` whose message is one line naming the source
(file or ``--set``), the dotted key, the value given and what is allowed.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .checks import check_scene
from .presets import resolve_scene
from .schema import Scene
from .values import join_key, show

OVERRIDE_SOURCE = "--set"


def _unknown(source: str, key: str, name: str, allowed: Iterable[str]) -> ConfigError:
    allowed = list(allowed)
    close = difflib.get_close_matches(name, allowed, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return ConfigError(source, key, f"unknown key{hint}; allowed: {', '.join(allowed)}")


def _check_rules(value: Any, meta: Mapping[str, Any], source: str, key: str) -> None:
    rules = [("gt", lambda a, b: a > b, ">"), ("ge", lambda a, b: a >= b, ">=")]
    rules += [("le", lambda a, b: a <= b, "<=")]
    for name, ok, sym in rules:
        if name in meta and not ok(value, meta[name]):
            unit = f" {meta['unit']}" if meta.get("unit") else ""
            raise ConfigError(source, key, f"got {show(value)}; allowed: {sym} {meta[name]}{unit}")
    if "choices" in meta and value not in meta["choices"]:
        choices = ", ".join(meta["choices"])
        raise ConfigError(source, key, f"got {show(value)}; allowed: {choices}")


def _scalar(tp: type, value: Any, meta: Mapping[str, Any], source: str, key: str) -> Any:
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, key, f"got {show(value)}; allowed: true or false")
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(source, key, f"got {show(value)}; allowed: an integer")
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(source, key, f"got {show(value)}; allowed: a number")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(source, key, f"got {show(value)}; allowed: a finite number")
    elif tp is str:
        if not isinstance(value, str):
            raise ConfigError(source, key, f"got {show(value)}; allowed: a string")
    _check_rules(value, meta, source, key)
    return value


def _convert(tp: Any, value: Any, meta: Mapping[str, Any], source: str, key: str) -> Any:
    if dataclasses.is_dataclass(tp):
        return build(tp, value, source, key)
    if typing.get_origin(tp) is tuple:
        elem = typing.get_args(tp)[0]
        if dataclasses.is_dataclass(elem):
            if not isinstance(value, list):
                raise ConfigError(source, key, f"got {show(value)}; allowed: an array of tables")
            return tuple(build(elem, v, source, join_key(key, i)) for i, v in enumerate(value))
        if not isinstance(value, list):
            if "length" in meta or not isinstance(value, int | float) or isinstance(value, bool):
                raise ConfigError(source, key, f"got {show(value)}; allowed: an array")
            value = [value]
        if "length" in meta and len(value) not in meta["length"]:
            sizes = " or ".join(str(n) for n in meta["length"])
            raise ConfigError(source, key, f"got {show(value)}; allowed: {sizes} numbers")
        if not value and "length" not in meta:
            raise ConfigError(source, key, "got []; allowed: at least one number")
        return tuple(_scalar(elem, v, meta, source, join_key(key, i)) for i, v in enumerate(value))
    return _scalar(tp, value, meta, source, key)


def build(cls: type, data: Any, source: str, prefix: str = "") -> Any:
    """Build dataclass ``cls`` from a TOML table, rejecting unknown keys and bad values."""
    if not isinstance(data, dict):
        raise ConfigError(source, prefix or "(top)", f"got {show(data)}; allowed: a table")
    hints = typing.get_type_hints(cls)
    known = {f.name: f for f in dataclasses.fields(cls)}
    for name in data:
        if name not in known:
            raise _unknown(source, join_key(prefix, name), name, known)
    kwargs = {
        name: _convert(hints[name], data[name], f.metadata, source, join_key(prefix, name))
        for name, f in known.items()
        if name in data
    }
    return cls(**kwargs)


def parse_override(assignment: str) -> tuple[str, Any]:
    """Split ``section.key=value``; the value is read as TOML, else as a bare string."""
    key, sep, raw = assignment.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(OVERRIDE_SOURCE, assignment, "expected section.key=value")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def apply_override(data: dict, key: str, value: Any) -> None:
    """Set dotted ``key`` (list entries addressed by index) in the raw scene table."""
    parts = key.split(".")
    cursor: Any = data
    for depth, part in enumerate(parts[:-1]):
        here = ".".join(parts[: depth + 1])
        if isinstance(cursor, list):
            if not part.isdigit() or int(part) >= len(cursor):
                n = len(cursor)
                raise ConfigError(OVERRIDE_SOURCE, here, f"no entry {part}; allowed: 0..{n - 1}")
            cursor = cursor[int(part)]
        else:
            nxt = cursor.setdefault(part, {})
            if not isinstance(nxt, dict | list):
                raise ConfigError(OVERRIDE_SOURCE, here, "is a value, not a table")
            cursor = nxt
    last = parts[-1]
    if isinstance(cursor, list):
        if not last.isdigit() or int(last) >= len(cursor):
            raise ConfigError(OVERRIDE_SOURCE, key, f"no entry {last}")
        cursor[int(last)] = value
    else:
        cursor[last] = value


def scene_from_dict(data: dict, source: str, overridden: Iterable[str] = ()) -> Scene:
    """Validate a raw table into a :class:`Scene`; errors in overridden keys name ``--set``."""
    overridden = tuple(overridden)
    try:
        scene = build(Scene, data, source)
        check_scene(scene, source)
    except ConfigError as err:
        if any(err.key == k or err.key.startswith(k + ".") for k in overridden):
            raise ConfigError(OVERRIDE_SOURCE, err.key, err.detail) from None
        raise
    return scene


def read_toml(path: str | Path) -> dict:
    """Read a TOML file, turning I/O and syntax errors into :class:`ConfigError`."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(str(path), "(file)", "no such scene file") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(str(path), "(toml)", f"malformed TOML: {err}") from None
    except OSError as err:
        raise ConfigError(str(path), "(file)", f"cannot read: {err.strerror}") from None


def _toml_value(value: Any) -> Any:
    """A Python value as TOML would give it: tuples as lists, numpy scalars as numbers."""
    if isinstance(value, tuple | list):
        return [_toml_value(v) for v in value]
    if isinstance(value, dict):
        return {k: _toml_value(v) for k, v in value.items()}
    if hasattr(value, "item") and callable(value.item):  # numpy scalars and 0-d arrays
        return value.item()
    return value


def load_scene(
    path: str | Path | Scene,
    overrides: Iterable[str] = (),
    *,
    set: Mapping[str, Any] | None = None,  # noqa: A002 - the command line's --set
) -> Scene:
    """Load a scene (a TOML path, a preset name such as ``"sea_snake"``, or a
    :class:`Scene` to change), apply ``section.key=value`` overrides and the ``set``
    mapping of dotted keys to Python values, and validate it. Errors in those keys
    are the command line's ``--set`` errors."""
    if isinstance(path, Scene):
        source, data = "(scene)", scene_to_dict(path)
    else:
        resolved = resolve_scene(str(path))
        source, data = str(resolved), read_toml(resolved)
    keys = []
    for assignment in overrides:
        key, value = parse_override(assignment)
        apply_override(data, key, value)
        keys.append(key)
    for key, value in (set or {}).items():
        apply_override(data, key, _toml_value(value))
        keys.append(key)
    return scene_from_dict(data, source, keys)


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    """The scene as the raw table a TOML file gives (lists, not tuples; an empty
    list, always a default, left out as TOML input cannot give it)."""

    def prune(table: Any) -> Any:
        if isinstance(table, dict):
            return {k: prune(v) for k, v in table.items() if v != []}
        if isinstance(table, list):
            return [prune(v) for v in table]
        return table

    return prune(_toml_value(dataclasses.asdict(scene)))
