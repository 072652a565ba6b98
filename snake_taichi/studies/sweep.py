"""``snake-taichi sweep``: every case of a spec's grid and zips, on a Dask cluster.

``DIR/results.csv`` gets a row per case as it finishes (a failed run is a result, with
its exit code); ``DIR/sweep.png`` draws the objectives. Run again with the same
``--out`` and the finished cases are skipped, interrupted ones resumed.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .cases import FINISHED, RESULT_KEYS, Case, read_result, run_case, status_of
from .engine import Engine
from .spec import Study
from .tables import Table

BASE_COLUMNS = ("status", "exit_code", "wall_s")
EXIT_OF = {"ok": 0, "failed": 3}


def results_columns(study: Study) -> list[str]:
    """case, each swept key, status, exit code, wall time, run.json's numbers, error."""
    return ["case", *study.swept, *BASE_COLUMNS, *RESULT_KEYS, "error"]


def make_cases(study: Study, out: Path, threads: int) -> list[Case]:
    """The sweep's cases, in spec order, each in DIR/cases/<id>."""
    return [
        Case(
            id=f"case_{i:03d}",
            dir=out / "cases" / f"case_{i:03d}",
            values=values,
            base=str(study.base),
            overrides=tuple(study.case_overrides(values)),
            threads=threads,
        )
        for i, values in enumerate(study.cases)
    ]


def finished_row(case: Case) -> dict[str, Any]:
    """The row of a case that already ran (from its run.json)."""
    row = read_result(case, None, 0.0)
    row["exit_code"] = EXIT_OF.get(row["status"])
    row["wall_s"] = None  # not measured: it ran in an earlier call
    return row


def run_sweep(
    study: Study,
    out: Path,
    engine: Engine,
    case_fn: Callable[[Case], dict[str, Any]] = run_case,
    progress: bool = True,
) -> dict[str, int]:
    """Run the cases not yet finished; returns counts of each status this call saw."""
    start_folder(study, out)
    table = Table(out / "results.csv", results_columns(study))
    recorded = {r["case"] for r in table.rows()}
    todo = []
    for case in make_cases(study, out, engine.threads):
        if status_of(case.dir) in FINISHED:
            if case.id not in recorded:  # finished, but stopped before its row was written
                table.append(case.values | finished_row(case))
            continue
        todo.append(case)
    counts: dict[str, int] = {"skipped": len(study.cases) - len(todo)}
    bar = progress_bar(len(study.cases), counts["skipped"], progress, "case")
    for case, row in engine.run(todo, case_fn):
        counts[row["status"]] = counts.get(row["status"], 0) + 1
        if row["status"] in FINISHED:
            table.append(case.values | row)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"{case.id}: {row['status']}")
    if bar is not None:
        bar.close()
    from .plots import plot_sweep

    plot_sweep(study, table.rows(), out / "sweep.png")
    return counts


def start_folder(study: Study, out: Path) -> None:
    """The study's folder, with a copy of its spec (kept from the first call)."""
    out.mkdir(parents=True, exist_ok=True)
    if not (out / "spec.toml").exists():
        shutil.copyfile(study.path, out / "spec.toml")


def progress_bar(total: int, initial: int, show: bool, unit: str) -> Any:
    """A tqdm bar over ``total`` items, ``initial`` done already (None unless ``show``)."""
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit=unit)
