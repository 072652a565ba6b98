"""A study's TOML spec: the base scene, its overrides, the cases and the cluster.

Every mistake is a :class:`ConfigError` naming the spec file and the key, raised
before any case runs: the command line prints it as one line and exits with 2.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import operator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config.dump import format_value
from ..config.load import load_scene, read_toml
from ..config.presets import resolve_scene
from ..config.schema import Scene
from ..errors import ConfigError
from ..run.results import NUMERIC_KEYS

SWEEP_KEYS = ("base", "set", "grid", "zip", "cluster")
OPTIMISE_KEYS = ("base", "set", "cluster", "optimise")
CLUSTER_KEYS = ("workers", "threads_per_run", "scheduler", "kind", "slurm")
SLURM_KEYS = ("cores", "memory", "walltime", "jobs", "queue", "account")
OPTIMISER_KEYS = ("objective", "goal", "budget", "popsize", "sigma", "seed", "constraints")
COMPARE = {"<=": operator.le, ">=": operator.ge, "<": operator.lt, ">": operator.gt}


@dataclass(frozen=True)
class Cluster:
    """Where the cases run (the command line's flags override these)."""

    workers: int = 0  # 0: cores // threads_per_run
    threads_per_run: int = 1
    scheduler: str = "local"  # or a scheduler's address, tcp://host:8786
    kind: str = "local"  # or "slurm"
    slurm: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Constraint:
    """``key op bound``, for example mean_power <= 200."""

    key: str
    op: str
    bound: float

    def holds(self, summary: dict[str, Any]) -> bool:
        value = summary.get(self.key)
        return isinstance(value, int | float) and COMPARE[self.op](value, self.bound)

    def __str__(self) -> str:
        return f"{self.key} {self.op} {self.bound:g}"


@dataclass(frozen=True)
class Optimiser:
    """CMA-ES settings, in the unit box of the parameters' bounds."""

    objective: str
    goal: str
    budget: int
    popsize: int
    sigma: float
    seed: int
    constraints: tuple[Constraint, ...]
    params: dict[str, tuple[float, float]]
    integer: frozenset[str]  # parameters whose bounds are integers: rounded

    def values(self, unit: list[float]) -> dict[str, Any]:
        """The parameters at a point of the unit box."""
        out: dict[str, Any] = {}
        for u, (key, (lo, hi)) in zip(unit, self.params.items(), strict=True):
            value = lo + min(max(float(u), 0.0), 1.0) * (hi - lo)
            out[key] = int(round(value)) if key in self.integer else value
        return out


@dataclass(frozen=True)
class Study:
    """A sweep (``cases``) or an optimisation (``optimiser``) over one base scene."""

    path: Path
    base: Path
    overrides: tuple[str, ...]
    cluster: Cluster
    cases: tuple[dict[str, Any], ...] = ()
    swept: tuple[str, ...] = ()
    optimiser: Optimiser | None = None

    def scene(self, values: dict[str, Any]) -> Scene:
        """The base scene with the spec's overrides and a case's values."""
        return load_scene(self.base, self.overrides, set=values)

    def case_overrides(self, values: dict[str, Any]) -> list[str]:
        """The case's --set arguments, after the spec's own."""
        return [*self.overrides, *(f"{k}={format_value(v)}" for k, v in values.items())]


def _fail(path: Path, key: str, message: str) -> ConfigError:
    return ConfigError(str(path), key, message)


def _only(path: Path, table: dict, allowed: tuple[str, ...], prefix: str = "") -> None:
    for key in table:
        if key not in allowed:
            name = f"{prefix}{key}"
            raise _fail(path, name, f"unknown key; allowed: {', '.join(allowed)}")


def _values(path: Path, key: str, values: Any) -> list:
    if not isinstance(values, list) or not values:
        raise _fail(path, key, f"got {values!r}; allowed: a non-empty array of values")
    return values


def _cluster(path: Path, data: Any) -> Cluster:
    if not isinstance(data, dict):
        raise _fail(path, "cluster", "allowed: a table")
    _only(path, data, CLUSTER_KEYS, "cluster.")
    cluster = Cluster(**{k: v for k, v in data.items()})
    for name in ("workers", "threads_per_run"):
        value, least = getattr(cluster, name), 0 if name == "workers" else 1
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise _fail(path, f"cluster.{name}", f"got {value!r}; allowed: an integer >= {least}")
    if cluster.kind not in ("local", "slurm"):
        raise _fail(path, "cluster.kind", f"got {cluster.kind!r}; allowed: local, slurm")
    check_scheduler(str(path), "cluster.scheduler", cluster.scheduler)
    _only(path, cluster.slurm, SLURM_KEYS, "cluster.slurm.")
    return cluster


def check_scheduler(source: str, key: str, value: Any) -> None:
    """``local`` or a Dask address (tcp://, tls://, ucx:// or inproc://)."""
    ok = isinstance(value, str) and (
        value == "local" or value.split("://")[0] in ("tcp", "tls", "ucx", "inproc")
    )
    if not ok or (value != "local" and "://" not in value):
        raise ConfigError(
            source, key, f"got {value!r}; allowed: local, or an address such as tcp://host:8786"
        )


def _sweep_cases(path: Path, data: dict) -> tuple[list[dict[str, Any]], list[str]]:
    """The cartesian product of [grid] and of each [[zip]] group (keys that vary together)."""
    axes: list[list[dict[str, Any]]] = []
    swept: list[str] = []
    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise _fail(path, "grid", "allowed: a table of key = [values]")
    for key, values in grid.items():
        axes.append([{key: v} for v in _values(path, f"grid.{key}", values)])
        swept.append(key)
    zips = data.get("zip", [])
    if not isinstance(zips, list):
        raise _fail(path, "zip", "allowed: an array of tables ([[zip]])")
    for i, group in enumerate(zips):
        if not isinstance(group, dict) or not group:
            raise _fail(path, f"zip.{i}", "allowed: a table of key = [values]")
        lengths = {k: len(_values(path, f"zip.{i}.{k}", v)) for k, v in group.items()}
        first = next(iter(lengths))
        for key, n in lengths.items():
            if n != lengths[first]:
                raise _fail(
                    path,
                    f"zip.{i}.{key}",
                    f"got {n} values against {lengths[first]} for {first}; allowed: equal "
                    "lengths (the keys of a zip vary together)",
                )
        axes.append([dict(zip(group, vs, strict=True)) for vs in zip(*group.values(), strict=True)])
        swept += list(group)
    if not axes:
        raise _fail(path, "grid", "got no swept key; allowed: [grid] or [[zip]] with keys")
    repeated = {k for k in swept if swept.count(k) > 1}
    if repeated:
        raise _fail(path, sorted(repeated)[0], "swept twice; allowed: each key in one place")
    cases = [
        {k: v for part in combo for k, v in part.items()} for combo in itertools.product(*axes)
    ]
    return cases, swept


def _optimiser(path: Path, data: Any) -> Optimiser:
    if not isinstance(data, dict):
        raise _fail(path, "optimise", "allowed: a table")
    params = data.get("params")
    _only(path, {k: v for k, v in data.items() if k != "params"}, OPTIMISER_KEYS, "optimise.")
    objective = data.get("objective")
    if objective not in NUMERIC_KEYS:
        raise _fail(
            path,
            "optimise.objective",
            f"got {objective!r}; allowed: a numeric run.json key: {', '.join(NUMERIC_KEYS)}",
        )
    goal = data.get("goal", "maximise")
    if goal not in ("maximise", "minimise"):
        raise _fail(path, "optimise.goal", f"got {goal!r}; allowed: maximise, minimise")
    # (least allowed, default); seed >= 1: pycma takes 0 as "seed from the clock"
    numbers = {"budget": (1, 8), "popsize": (2, 8), "seed": (1, 1)}
    got: dict[str, Any] = {}
    for name, (least, default) in numbers.items():
        value = data.get(name, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise _fail(path, f"optimise.{name}", f"got {value!r}; allowed: an integer >= {least}")
        got[name] = value
    sigma = data.get("sigma", 0.25)
    if isinstance(sigma, bool) or not isinstance(sigma, int | float) or not 0 < sigma <= 1:
        raise _fail(
            path, "optimise.sigma", f"got {sigma!r}; allowed: 0 < sigma <= 1 (the unit box)"
        )
    got["sigma"] = float(sigma)
    if got["budget"] < got["popsize"]:
        raise _fail(
            path, "optimise.budget", f"got {got['budget']}; allowed: >= popsize ({got['popsize']})"
        )
    if not isinstance(params, dict) or not params:
        raise _fail(path, "optimise.params", "allowed: a table of key = [low, high]")
    bounds, integer = {}, set()
    for key, pair in params.items():
        ok = isinstance(pair, list) and len(pair) == 2
        ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in pair)
        if not ok or not math.isfinite(pair[0]) or not math.isfinite(pair[1]) or pair[0] >= pair[1]:
            raise _fail(
                path,
                f"optimise.params.{key}",
                f"got {pair!r}; allowed: [low, high] with low < high",
            )
        bounds[key] = (float(pair[0]), float(pair[1]))
        if all(isinstance(v, int) for v in pair):
            integer.add(key)
    constraints = tuple(
        _constraint(path, f"optimise.constraints.{i}", c)
        for i, c in enumerate(data.get("constraints", []))
    )
    return Optimiser(
        objective=objective,
        goal=goal,
        constraints=constraints,
        params=bounds,
        integer=frozenset(integer),
        **got,
    )


def _constraint(path: Path, key: str, text: Any) -> Constraint:
    parts = text.split() if isinstance(text, str) else []
    if len(parts) == 3 and parts[0] in NUMERIC_KEYS and parts[1] in COMPARE:
        try:
            return Constraint(parts[0], parts[1], float(parts[2]))
        except ValueError:
            pass
    raise _fail(
        path, key, f"got {text!r}; allowed: 'KEY OP NUMBER' with a run.json key and <=, >=, <, >"
    )


def _validated(study: Study, values: dict[str, Any], where: str) -> None:
    """Raise the scene's error for one case, naming the spec and the case's key."""
    try:
        study.scene(values)
    except ConfigError as err:
        raise _fail(study.path, f"{where}: {err.key}", err.detail) from None


def load_study(path: str | Path, kind: str) -> Study:
    """Read and check a ``sweep`` or ``optimise`` spec, and every scene it makes."""
    path = Path(path)
    data = read_toml(path)
    _only(path, data, SWEEP_KEYS if kind == "sweep" else OPTIMISE_KEYS)
    if "base" not in data or not isinstance(data["base"], str):
        raise _fail(path, "base", "missing; allowed: a preset name or a scene TOML path")
    base_name = data["base"]
    base = Path(base_name)
    if not base.is_absolute() and (path.parent / base).exists():
        base = path.parent / base  # a scene file beside the spec
    try:
        base = resolve_scene(str(base))
    except ConfigError:
        raise _fail(
            path, "base", f"got {base_name!r}; allowed: a preset name or a scene file"
        ) from None
    overrides = data.get("set", [])
    if not isinstance(overrides, list) or not all(isinstance(s, str) for s in overrides):
        raise _fail(path, "set", "allowed: an array of 'key=value' strings")
    cluster = _cluster(path, data.get("cluster", {}))
    study = Study(path=path, base=base, overrides=tuple(overrides), cluster=cluster)
    _validated(study, {}, "set")
    if kind == "sweep":
        cases, swept = _sweep_cases(path, data)
        study = dataclasses.replace(study, cases=tuple(cases), swept=tuple(swept))
        for i, case in enumerate(cases):
            _validated(study, case, f"case {i}")
        return study
    if "optimise" not in data:
        raise _fail(path, "optimise", "missing; allowed: an [optimise] table")
    opt = _optimiser(path, data["optimise"])
    study = dataclasses.replace(study, optimiser=opt, swept=tuple(opt.params))
    for corner in ([0.0] * len(opt.params), [1.0] * len(opt.params), [0.5] * len(opt.params)):
        _validated(study, opt.values(corner), "optimise.params")
    return study
