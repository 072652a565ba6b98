"""``snake-taichi optimise``: CMA-ES (pycma's ask and tell) over a spec's parameters.

The search runs in the unit box of the bounds; one generation is one batch of cases
on the engine. A failed case, or one that breaks a constraint, scores as a penalty:
one worse than the worst feasible score so far (CMA-ES uses only the ranking).
``DIR/history.csv`` holds every case, ``DIR/best.toml`` the best scene with every key
and ``DIR/optimise.png`` the curve. The strategy and numpy's random state (which
pycma draws from) are pickled after each generation, so that a rerun with the same
``--out`` goes on where it stopped and draws the same cases: the same spec and seed
give the same history on the CPU.
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..config.dump import dump_scene
from .cases import FINISHED, Case, run_case, status_of
from .engine import Engine
from .spec import Optimiser, Study
from .sweep import finished_row, progress_bar, start_folder
from .tables import Table, number

STATE = "strategy.pkl"


def history_columns(opt: Optimiser) -> list[str]:
    """generation, case, each parameter, objective, score, status."""
    return ["generation", "case", *opt.params, "objective", "score", "status"]


def score(opt: Optimiser, row: dict[str, Any]) -> tuple[float, bool]:
    """(what CMA-ES minimises, feasible): -objective to maximise; NaN and False for a
    failed run, a missing objective or a broken constraint (the caller's penalty)."""
    value = row.get(opt.objective)
    feasible = row.get("status") == "ok" and isinstance(value, int | float)
    feasible = feasible and math.isfinite(value) and all(c.holds(row) for c in opt.constraints)
    if not feasible:
        return math.nan, False
    return (-value if opt.goal == "maximise" else value), True


def _strategy(opt: Optimiser, path: Path) -> tuple[Any, int]:
    import cma

    if path.exists():
        with path.open("rb") as fh:
            es, random_state, generation = pickle.load(fh)
        np.random.set_state(random_state)
        return es, generation
    options = {"bounds": [0.0, 1.0], "popsize": opt.popsize, "seed": opt.seed, "verbose": -9}
    return cma.CMAEvolutionStrategy([0.5] * len(opt.params), opt.sigma, options), 0


def run_optimise(
    study: Study,
    out: Path,
    engine: Engine,
    case_fn: Callable[[Case], dict[str, Any]] = run_case,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the remaining generations; returns the best case's row of history.csv."""
    opt = study.optimiser
    start_folder(study, out)
    history = Table(out / "history.csv", history_columns(opt))
    es, generation = _strategy(opt, out / STATE)
    generations = opt.budget // opt.popsize
    bar = progress_bar(generations, generation, progress, "generation")
    while generation < generations and not engine.stopped:
        unit = es.ask()
        cases = [_case(study, out, engine, generation, j, list(x)) for j, x in enumerate(unit)]
        rows = _evaluate(cases, engine, case_fn)
        if engine.stopped:
            break  # this generation is asked again on the rerun (the random state is saved)
        _tell(es, opt, history, generation, unit, cases, rows)
        generation += 1
        with (out / STATE).open("wb") as fh:
            pickle.dump((es, np.random.get_state(), generation), fh)
        if bar is not None:
            best = best_row(opt, history.rows())
            bar.update(1)
            bar.set_postfix_str(f"best {opt.objective} = {best['objective'] if best else '-'}")
    if bar is not None:
        bar.close()
    best = best_row(opt, history.rows())
    if best is not None:
        values = {k: _param(opt, k, best[k]) for k in opt.params}
        (out / "best.toml").write_text(dump_scene(study.scene(values)))
    from .plots import plot_optimise

    plot_optimise(opt, history.rows(), out / "optimise.png")
    return best or {}


def _case(study: Study, out: Path, engine: Engine, gen: int, j: int, x: list[float]) -> Case:
    values = study.optimiser.values(x)
    cid = f"g{gen:03d}_c{j:02d}"
    return Case(
        id=cid,
        dir=out / "cases" / cid,
        values=values,
        base=str(study.base),
        overrides=tuple(study.case_overrides(values)),
        threads=engine.threads,
    )


def _evaluate(cases: list[Case], engine: Engine, case_fn) -> dict[str, dict[str, Any]]:
    """Each case's row; a case that ran before (a resumed generation) is not rerun."""
    rows = {c.id: finished_row(c) for c in cases if status_of(c.dir) in FINISHED}
    todo = [c for c in cases if c.id not in rows]
    for case, row in engine.run(todo, case_fn):
        rows[case.id] = row
    return rows


def _tell(es, opt: Optimiser, history: Table, gen: int, unit, cases, rows) -> None:
    """Score the generation (penalties after the feasible scores are known), tell
    CMA-ES the scores of the asked points ``unit``, and write the generation's rows."""
    feasible = [number(r["score"]) for r in history.rows() if r["status"] == "ok"]
    scored = [(case, rows[case.id], *score(opt, rows[case.id])) for case in cases]
    feasible += [value for _, _, value, ok in scored if ok]
    worst = max((v for v in feasible if v is not None), default=0.0)
    values = [value if ok else worst + 1.0 for _, _, value, ok in scored]
    es.tell(unit, values)
    for (case, row, _, ok), value in zip(scored, values, strict=True):
        status = row["status"] if ok or row["status"] != "ok" else "infeasible"
        objective = row.get(opt.objective)
        history.append(
            {"generation": gen, "case": case.id, **case.values, "objective": objective,
             "score": value, "status": status}
        )  # fmt: skip


def best_row(opt: Optimiser, rows: list[dict[str, str]]) -> dict[str, str] | None:
    """The feasible row with the lowest score (the earliest among equals)."""
    ok = [r for r in rows if r["status"] == "ok" and number(r["score"]) is not None]
    return min(ok, key=lambda r: number(r["score"])) if ok else None


def _param(opt: Optimiser, key: str, text: str) -> Any:
    value = float(text)
    return int(round(value)) if key in opt.integer else value
