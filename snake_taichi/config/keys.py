"""The scene-key reference, read straight from the schema: every key with its type,
default, unit, allowed values and meaning (``snake-taichi keys``, docs/scene-keys.md)."""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass

from .dump import format_value
from .schema import Scene

COLUMNS = ("key", "type", "default", "unit", "allowed", "meaning")


@dataclass(frozen=True)
class KeyInfo:
    """One scene key."""

    key: str  # dotted, with N for an entry of an array of tables
    type: str
    default: str
    unit: str
    allowed: str
    meaning: str

    def row(self) -> tuple[str, ...]:
        """The values in :data:`COLUMNS` order."""
        return tuple(getattr(self, c) for c in COLUMNS)


def _type_name(tp: typing.Any, meta: typing.Mapping[str, typing.Any]) -> str:
    if typing.get_origin(tp) is tuple:
        elem = typing.get_args(tp)[0].__name__
        sizes = meta.get("length")
        return f"{elem}[{' or '.join(map(str, sizes))}]" if sizes else f"{elem}[]"
    return tp.__name__


def _allowed(meta: typing.Mapping[str, typing.Any]) -> str:
    bounds = (("gt", ">"), ("ge", ">="), ("le", "<="))
    rules = [f"{sym} {meta[name]:g}" for name, sym in bounds if name in meta]
    if "choices" in meta:
        rules.append(" | ".join(meta["choices"]))
    return ", ".join(rules)


def _default(field: dataclasses.Field) -> typing.Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    return field.default_factory()


def scene_keys(cls: type = Scene, prefix: str = "") -> list[KeyInfo]:
    """Every key of ``cls`` (the whole scene by default), in schema order, tables after
    the keys they hold."""
    hints = typing.get_type_hints(cls)
    keys: list[KeyInfo] = []
    tables: list[tuple[str, type]] = []
    for f in dataclasses.fields(cls):
        tp, name = hints[f.name], f"{prefix}{f.name}"
        elem = typing.get_args(tp)[0] if typing.get_origin(tp) is tuple else None
        if dataclasses.is_dataclass(tp):
            tables.append((f"{name}.", tp))
        elif elem is not None and dataclasses.is_dataclass(elem):
            tables.append((f"{name}.N.", elem))
        else:
            meta = f.metadata
            keys.append(
                KeyInfo(
                    key=name,
                    type=_type_name(tp, meta),
                    default=format_value(_default(f)),
                    unit=meta.get("unit", ""),
                    allowed=_allowed(meta),
                    meaning=meta.get("doc", ""),
                )
            )
    for sub, tp in tables:
        keys += scene_keys(tp, sub)
    return keys


def section_of(key: str) -> str:
    """The table a key belongs to: ``bodies.N.gait`` for ``bodies.N.gait.frequency``."""
    return key.rpartition(".")[0] or "(top)"


def keys_in(section: str | None) -> list[KeyInfo]:
    """The keys under ``section`` (a dotted prefix such as ``sph`` or ``bodies.gait``;
    None for all); an entry index may be written N, a number or left out."""
    everything = scene_keys()
    if not section:
        return everything
    want = [p for p in section.split(".") if not p.isdigit() and p != "N"]
    return [k for k in everything if [p for p in k.key.split(".") if p != "N"][: len(want)] == want]


def text_table(keys: list[KeyInfo]) -> str:
    """The keys as aligned plain text, one per line."""
    rows = [COLUMNS, *(k.row() for k in keys)]
    widths = [max(len(r[c]) for r in rows) for c in range(len(COLUMNS) - 1)]
    lines = [
        "  ".join(v.ljust(w) for v, w in zip(r[:-1], widths, strict=True)) + "  " + r[-1]
        for r in rows
    ]
    return "\n".join(line.rstrip() for line in lines) + "\n"


def markdown(keys: list[KeyInfo]) -> str:
    """docs/scene-keys.md: one table per section."""
    out = [
        "# Scene keys",
        "",
        "Generated from `snake_taichi/config/schema.py` by `snake-taichi keys --markdown`; a "
        "test fails when this file is stale. `N` is an entry of an array of tables "
        "(`[[bodies]]`, `[[probes]]`): `--set bodies.0.gait.frequency=1.5`.",
    ]
    section = None
    for k in keys:
        if section_of(k.key) != section:
            section = section_of(k.key)
            out += ["", f"## `{section}`", "", "| " + " | ".join(COLUMNS) + " |"]
            out.append("|" + "---|" * len(COLUMNS))
        cells = [f"`{k.key}`", k.type, f"`{k.default}`", k.unit, k.allowed, k.meaning]
        out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(out) + "\n"
