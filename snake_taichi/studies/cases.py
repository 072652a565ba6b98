"""One case of a study: a subprocess of the command line, and its row of results.

Each case is ``python -m snake_taichi run BASE --set ... --out DIR --no-render
--threads T`` (or ``resume DIR`` for a case a stop interrupted) in its own process,
never a Simulation inside the Dask worker: Taichi compiles kernels from their source
files and keeps one runtime per process, signal handlers (which write a run's
checkpoint on SIGINT) can only be set in a main thread, and forking a process after
``ti.init`` is unsafe. A subprocess has none of these problems, gets the command
line's exit codes and checkpoints, and a crash stays inside its case.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..run.results import NUMERIC_KEYS, RUN_JSON

FINISHED = ("ok", "failed")
# run.json's numbers in a case's row; the row's own wall_s is the case's whole wall time
# (start-up, compiling and writing included), not run.json's stepping time
RESULT_KEYS = tuple(
    k for k in NUMERIC_KEYS if k != "wall_s"
)  # a case with one of these in run.json is a result
STOP_EVENT = "snake-taichi-study-stop"  # the default Dask Event that interrupts cases


@dataclass(frozen=True)
class Case:
    """A case: its id, its folder, its values and the command line that runs it."""

    id: str
    dir: Path
    values: dict[str, Any]
    base: str
    overrides: tuple[str, ...]
    threads: int = 1
    stop_event: str = STOP_EVENT  # the Dask Event whose setting interrupts the case

    def argv(self) -> list[str]:
        """The command line: a fresh run, or the resume of an interrupted one."""
        tail = ["--no-render", "--threads", str(self.threads)]
        if (self.dir / "checkpoint.npz").exists() and status_of(self.dir) == "interrupted":
            return [sys.executable, "-m", "snake_taichi", "resume", str(self.dir), *tail]
        sets = [a for s in self.overrides for a in ("--set", s)]
        return [sys.executable, "-m", "snake_taichi", "run", self.base, *sets,
                "--out", str(self.dir), *tail]  # fmt: skip


def status_of(folder: Path) -> str | None:
    """The status in a case folder's run.json, or None."""
    try:
        return json.loads((folder / RUN_JSON).read_text()).get("status")
    except (OSError, json.JSONDecodeError):
        return None


def read_result(case: Case, code: int | None, wall_s: float) -> dict[str, Any]:
    """A case's row: id, status, exit code, wall time (s) and run.json's numbers."""
    try:
        summary = json.loads((case.dir / RUN_JSON).read_text())
    except (OSError, json.JSONDecodeError):
        summary = {"status": "lost"}
    row: dict[str, Any] = {}
    for key in RESULT_KEYS:
        value = summary.get(key)
        row[key] = value if isinstance(value, int | float) and not isinstance(value, bool) else None
    row.update(case=case.id, status=summary.get("status", "lost"), exit_code=code, wall_s=wall_s)
    row["error"] = summary.get("error", "")
    return row


def run_case(case: Case, should_stop: Callable[[], bool] | None = None) -> dict[str, Any]:
    """Run ``case`` to its end (or, once ``should_stop()``, interrupt it: it writes its
    checkpoint) and return its row. Runs inside a Dask worker."""
    if should_stop is None:
        should_stop = _stop_event(case.stop_event)
    if should_stop():  # the study stopped before this case started: leave it for a rerun
        return {"case": case.id, "status": "not started", "exit_code": None, "wall_s": 0.0}
    if case.dir.exists() and status_of(case.dir) not in ("interrupted",):
        for child in sorted(case.dir.rglob("*"), reverse=True):  # a run killed mid-way
            child.unlink() if child.is_file() else child.rmdir()
    case.dir.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    log = (case.dir.parent / f"{case.id}.log").open("a")
    with log:
        proc = subprocess.Popen(case.argv(), stdout=log, stderr=subprocess.STDOUT)
        stopping = False
        while True:
            try:
                code = proc.wait(timeout=0.5)
                break
            except subprocess.TimeoutExpired:
                if not stopping and should_stop():
                    proc.send_signal(signal.SIGINT)
                    stopping = True
    return read_result(case, code, time.perf_counter() - t0)


def _stop_event(name: str) -> Callable[[], bool]:
    """Whether the study's client asked the cases to stop (a Dask Event), when this
    runs on a Dask worker; never otherwise."""
    try:
        from distributed import Event, get_worker

        get_worker()
    except (ImportError, ValueError):
        return lambda: False
    event = Event(name)
    return event.is_set
