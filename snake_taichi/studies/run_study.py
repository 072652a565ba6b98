"""The two commands' shared start: the spec checked, the extra present, the folder,
the engine with the flags over the spec's [cluster], and the summary line."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .engine import Engine, studies_available
from .spec import check_scheduler, load_study

EXIT_OK, EXIT_INTERRUPTED = 0, 130


def study_command(kind: str, spec: str, flags: dict[str, Any]) -> int:
    """Run ``snake-taichi sweep`` or ``optimise``; returns the exit status."""
    if not studies_available():
        raise ConfigError(
            kind,
            "(extra)",
            "dask.distributed and cma are not installed; allowed: pip install "
            "'snake_taichi[studies]' (make run and make test install it)",
        )
    study = load_study(spec, kind)
    cluster = study.cluster
    threads = flags.get("threads_per_run") or cluster.threads_per_run
    workers = flags.get("workers") or cluster.workers
    scheduler = flags.get("scheduler") or cluster.scheduler
    check_scheduler("--scheduler", "--scheduler", scheduler)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = Path(flags.get("out") or f"renders/{kind}-{Path(spec).stem}-{stamp}")
    engine = Engine(cluster, workers, threads, scheduler, flags.get("dashboard", False))
    with engine:
        if kind == "sweep":
            from .sweep import run_sweep

            counts = run_sweep(study, out, engine, progress=flags.get("progress", True))
            done = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()) if n)
            print(f"snake-taichi: sweep: {done}: {out / 'results.csv'}")
        else:
            from .optimise import run_optimise

            best = run_optimise(study, out, engine, progress=flags.get("progress", True))
            opt = study.optimiser
            if best:
                print(f"snake-taichi: optimise: best {opt.objective} = {best['objective']} "
                      f"({best['case']}): {out / 'best.toml'}")  # fmt: skip
            else:
                print(f"snake-taichi: optimise: no feasible case yet: {out / 'history.csv'}")
    if engine.stopped:
        print(f"snake-taichi: interrupted; the same command with --out {out} goes on")
        return EXIT_INTERRUPTED
    return EXIT_OK
