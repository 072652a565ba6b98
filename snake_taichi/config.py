"""Loading, validating, overriding and writing scenes (TOML <-> :class:`Scene`).

Every error is a :class:`ConfigError` whose message is one line naming the source
(file or ``--set``), the dotted key, the value given and what is allowed.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import tomllib
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .schema import WALL_NAMES, Body, Scene

OVERRIDE_SOURCE = "--set"


class ConfigError(ValueError):
    """A user mistake in a scene or on the command line (exit status 2)."""

    def __init__(self, source: str, key: str, message: str) -> None:
        super().__init__(f"{source}: {key}: {message}")
        self.source, self.key, self.detail = source, key, message


def _show(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a table"
    return repr(value) if not isinstance(value, list) else json.dumps(value, default=str)


def _join(prefix: str, name: str | int) -> str:
    return f"{prefix}.{name}" if prefix else str(name)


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
            raise ConfigError(source, key, f"got {_show(value)}; allowed: {sym} {meta[name]}{unit}")
    if "choices" in meta and value not in meta["choices"]:
        choices = ", ".join(meta["choices"])
        raise ConfigError(source, key, f"got {_show(value)}; allowed: {choices}")


def _scalar(tp: type, value: Any, meta: Mapping[str, Any], source: str, key: str) -> Any:
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, key, f"got {_show(value)}; allowed: true or false")
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(source, key, f"got {_show(value)}; allowed: an integer")
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(source, key, f"got {_show(value)}; allowed: a number")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(source, key, f"got {_show(value)}; allowed: a finite number")
    elif tp is str:
        if not isinstance(value, str):
            raise ConfigError(source, key, f"got {_show(value)}; allowed: a string")
    _check_rules(value, meta, source, key)
    return value


def _convert(tp: Any, value: Any, meta: Mapping[str, Any], source: str, key: str) -> Any:
    if dataclasses.is_dataclass(tp):
        return build(tp, value, source, key)
    if typing.get_origin(tp) is tuple:
        elem = typing.get_args(tp)[0]
        if dataclasses.is_dataclass(elem):
            if not isinstance(value, list):
                raise ConfigError(source, key, f"got {_show(value)}; allowed: an array of tables")
            return tuple(build(elem, v, source, _join(key, i)) for i, v in enumerate(value))
        if not isinstance(value, list):
            if "length" in meta or not isinstance(value, int | float) or isinstance(value, bool):
                raise ConfigError(source, key, f"got {_show(value)}; allowed: an array")
            value = [value]
        if "length" in meta and len(value) not in meta["length"]:
            sizes = " or ".join(str(n) for n in meta["length"])
            raise ConfigError(source, key, f"got {_show(value)}; allowed: {sizes} numbers")
        if not value and "length" not in meta:
            raise ConfigError(source, key, "got []; allowed: at least one number")
        return tuple(_scalar(elem, v, meta, source, _join(key, i)) for i, v in enumerate(value))
    return _scalar(tp, value, meta, source, key)


def build(cls: type, data: Any, source: str, prefix: str = "") -> Any:
    """Build dataclass ``cls`` from a TOML table, rejecting unknown keys and bad values."""
    if not isinstance(data, dict):
        raise ConfigError(source, prefix or "(top)", f"got {_show(data)}; allowed: a table")
    hints = typing.get_type_hints(cls)
    known = {f.name: f for f in dataclasses.fields(cls)}
    for name in data:
        if name not in known:
            raise _unknown(source, _join(prefix, name), name, known)
    kwargs = {
        name: _convert(hints[name], data[name], f.metadata, source, _join(prefix, name))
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


def load_scene(path: str | Path, overrides: Iterable[str] = ()) -> Scene:
    """Load a TOML scene, apply ``section.key=value`` overrides, and validate it."""
    data = read_toml(path)
    keys = []
    for assignment in overrides:
        key, value = parse_override(assignment)
        apply_override(data, key, value)
        keys.append(key)
    return scene_from_dict(data, str(path), keys)


# ---------------------------------------------------------------- cross-field checks


def _fail(source: str, key: str, message: str) -> typing.NoReturn:
    raise ConfigError(source, key, message)


def check_scene(scene: Scene, source: str) -> None:
    """Checks that involve several keys: dimensions, walls, bodies inside the domain."""
    dom, dim = scene.domain, scene.dim
    if len(dom.upper) != dim:
        _fail(source, "domain.upper", f"got {len(dom.upper)} numbers; allowed: {dim} like lower")
    for ax in range(dim):
        if dom.upper[ax] <= dom.lower[ax]:
            _fail(source, f"domain.upper.{ax}", f"got {dom.upper[ax]}; allowed: > lower")
    if len(scene.sph.gravity) != dim:
        n = len(scene.sph.gravity)
        _fail(source, "sph.gravity", f"got {n} numbers; allowed: {dim} (the domain's dimension)")
    for ax in range(dim):
        lo, hi = getattr(dom.walls, WALL_NAMES[2 * ax]), getattr(dom.walls, WALL_NAMES[2 * ax + 1])
        if (lo == "periodic") != (hi == "periodic"):
            key = f"domain.walls.{WALL_NAMES[2 * ax + 1]}"
            _fail(
                source,
                key,
                f"got {_show(hi)} with {WALL_NAMES[2 * ax]} = {_show(lo)}; "
                "allowed: periodic on both faces of an axis or on neither",
            )
    dx = scene.fluid.spacing
    for ax in range(dim):
        if dom.upper[ax] - dom.lower[ax] < 2 * dx:
            _fail(source, "fluid.spacing", f"got {dx}; allowed: at most half the domain's extent")
    # a periodic axis holds 3 neighbour-list radii (1 + skin) * 2h (grid.py; 2h is
    # kernels.SUPPORT, written out so that loading a scene does not import taichi)
    reach = (1.0 + scene.sph.neighbour_skin) * 2.0 * scene.sph.h_factor * dx
    for ax in range(dim):
        extent = dom.upper[ax] - dom.lower[ax]
        if getattr(dom.walls, WALL_NAMES[2 * ax]) == "periodic" and extent < 3 * reach:
            _fail(
                source,
                f"domain.upper.{ax}",
                f"got a periodic extent of {extent:g} m; allowed: at least 3 neighbour-list "
                f"radii, 3 (1 + sph.neighbour_skin) 2 sph.h_factor fluid.spacing = "
                f"{3 * reach:.4g} m",
            )
    for i, block in enumerate(scene.fluid.blocks):
        key = f"fluid.blocks.{i}"
        if len(block.lower) != dim or len(block.upper) != dim:
            _fail(source, key, f"allowed: {dim} numbers in lower and upper")
        for ax in range(dim):
            if not dom.lower[ax] <= block.lower[ax] < block.upper[ax] <= dom.upper[ax]:
                _fail(
                    source, f"{key}.upper", "allowed: domain.lower <= lower < upper <= domain.upper"
                )
    if scene.fluid.enabled and not scene.fluid.fill_domain and not scene.fluid.blocks:
        _fail(source, "fluid.blocks", "got none with fill_domain = false; allowed: one or more")
    for name in ("width", "height"):
        value = getattr(scene.render, name)
        if value % 2:
            _fail(
                source,
                f"render.{name}",
                f"got {value}; allowed: an even number of pixels (H.264 with yuv420p)",
            )
    lo, hi = scene.render.range
    if (lo, hi) != (0.0, 0.0) and hi <= lo:
        _fail(source, "render.range", f"got {[lo, hi]}; allowed: [low, high] with high > low")
    for i, body in enumerate(scene.bodies):
        _check_body(scene, body, f"bodies.{i}", source)
    if dom.sponge.length > 0:
        _check_sponge(scene, source)


def _check_sponge(scene: Scene, source: str) -> None:
    dom, key = scene.domain, "domain.sponge.length"
    if dom.walls.x_min != "periodic" or not scene.bodies:
        _fail(
            source,
            key,
            f"got {dom.sponge.length:g} m; allowed: 0, or a length with x periodic and a "
            "body (the band stays opposite bodies.0)",
        )
    from .layout import body_length

    room = dom.upper[0] - dom.lower[0] - body_length(scene.bodies[0])
    if dom.sponge.length >= room:
        _fail(
            source,
            key,
            f"got {dom.sponge.length:g} m; allowed: < {room:g} m (the channel less the "
            "body's length, so the band never reaches the body)",
        )


def body_radii(body: Body) -> tuple[float, ...]:
    """Radius of each metaball: the given list, or one radius tapered linearly to the tail."""
    if len(body.radius) == body.count:
        return body.radius
    r0, n = body.radius[0], body.count
    return tuple(r0 * (1.0 + (body.taper - 1.0) * i / max(n - 1, 1)) for i in range(n))


def _check_body(scene: Scene, body: Body, key: str, source: str) -> None:
    dim, dom = scene.dim, scene.domain
    if dim != 2:
        _fail(
            source,
            key,
            "got a body in a 3D domain; allowed: bodies in 2D scenes (3D swimmers "
            "are not implemented yet)",
        )
    if len(body.radius) not in (1, body.count):
        _fail(
            source,
            f"{key}.radius",
            f"got {len(body.radius)} radii; allowed: 1 or count ({body.count})",
        )
    for j, r in enumerate(body.radius):
        if r <= 0:
            _fail(source, f"{key}.radius.{j}", f"got {r}; allowed: > 0 m")
    for name in ("head", "direction"):
        if len(getattr(body, name)) != dim:
            _fail(source, f"{key}.{name}", f"allowed: {dim} numbers (the domain's dimension)")
    if math.hypot(*body.direction) == 0.0:
        _fail(source, f"{key}.direction", "got a zero vector; allowed: any nonzero vector")
    if body.coupling == "kernel" and scene.sph.density == "continuity":
        # the kernel-mode solid share enters rho only through the summation (fluid.py)
        _fail(
            source,
            f"{key}.coupling",
            'got "kernel" with sph.density = "continuity"; allowed: "boundary", or '
            '"kernel" with sph.density = "summation"',
        )
    if body.skin and body.coupling != "boundary":
        _fail(
            source,
            f"{key}.skin",
            'got true with coupling = "kernel"; allowed: false, or true with coupling = "boundary"',
        )
    _check_gait(body, key, source)
    radii = body_radii(body)
    for j in range(body.count - 1):
        if body.spacing < radii[j] + radii[j + 1]:
            _fail(
                source,
                f"{key}.spacing",
                f"got {body.spacing} m: metaballs {j} and {j + 1} "
                f"overlap at rest; allowed: >= {radii[j] + radii[j + 1]:g} m",
            )
    if scene.fluid.enabled and 2 * min(radii) < 2 * scene.fluid.spacing:
        _fail(
            source,
            "fluid.spacing",
            f"got {scene.fluid.spacing} m: fewer than 2 particles "
            f"across the smallest metaball (diameter {2 * min(radii):g} m); allowed: <= "
            f"{min(radii):g} m",
        )
    from .layout import chain_centres

    for j, (r, (cx, cy)) in enumerate(zip(radii, chain_centres(body), strict=True)):
        for ax, c in enumerate((cx, cy)):
            lo, hi = dom.lower[ax], dom.upper[ax]
            wall_lo = getattr(dom.walls, WALL_NAMES[2 * ax])
            if wall_lo == "periodic":
                continue
            if c - r < lo or c + r > hi:
                _fail(
                    source,
                    f"{key}.head",
                    f"got {list(body.head)}: metaball {j} at "
                    f"({cx:g}, {cy:g}) with radius {r:g} leaves the domain or overlaps a wall; "
                    f"allowed: every metaball inside {list(dom.lower)}..{list(dom.upper)}",
                )


def _check_gait(body: Body, key: str, source: str) -> None:
    g = body.gait
    if g.mode == "force":
        if g.heading_gain > 0:
            _fail(
                source,
                f"{key}.gait.heading_gain",
                f'got {g.heading_gain:g} with mode = "force"; allowed: 0, or any value '
                'with mode = "curvature"',
            )
        return
    if body.count < 3:
        _fail(
            source,
            f"{key}.count",
            f'got {body.count} with gait.mode = "curvature"; allowed: >= 3 (a joint '
            "needs two links)",
        )
    if body.bending <= 0:
        _fail(
            source,
            f"{key}.bending",
            'got 0 with gait.mode = "curvature"; allowed: > 0 N m/rad (the muscles\' stiffness)',
        )
    if g.start != "ramp":
        _fail(
            source,
            f"{key}.gait.start",
            f'got "{g.start}" with mode = "curvature"; allowed: "ramp" (the body starts straight)',
        )


# ---------------------------------------------------------------- writing TOML


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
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
        else:
            lines.append(f"{f.name} = {_fmt(value)}")
    for name, value, is_array in tables:
        sub = _join(path, name)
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
