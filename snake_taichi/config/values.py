"""How a key and a value are written in a one-line :class:`ConfigError` message."""

from __future__ import annotations

import json
from typing import Any


def show(value: Any) -> str:
    """A value as the user wrote it in TOML (strings quoted, booleans lower case)."""
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a table"
    return repr(value) if not isinstance(value, list) else json.dumps(value, default=str)


def join_key(prefix: str, name: str | int) -> str:
    """The dotted key of ``name`` under ``prefix`` (list entries by index)."""
    return f"{prefix}.{name}" if prefix else str(name)
