"""Cases on a Dask cluster: a LocalCluster by default, a running scheduler by address,
or SLURM jobs through dask-jobqueue; results as cases finish, and a clean stop.

SIGINT stops a study cleanly: the engine sets a Dask Event that every running case
polls (it then sends SIGINT to its run, which writes its checkpoint), cases not yet
started return at once, and the finished ones keep their rows.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import threading
import uuid
from collections.abc import Callable, Iterator
from typing import Any

from .cases import Case, run_case
from .spec import Cluster

RETRIES = 2  # a case whose worker is lost is run again, this many times at most
# (a scheduler elsewhere has its own distributed.scheduler.allowed-failures)


def studies_available() -> bool:
    """Whether the optional extra (dask.distributed, pycma) is installed."""
    try:
        import cma  # noqa: F401
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


class Engine:
    """A Dask client for one study; :meth:`run` yields (case, row) as cases finish."""

    def __init__(
        self,
        cluster: Cluster,
        workers: int = 0,
        threads: int = 1,
        scheduler: str = "local",
        dashboard: bool = False,
    ) -> None:
        self.cluster, self.threads, self.dashboard = cluster, threads, dashboard
        self.workers, self.scheduler = workers, scheduler
        self.stop_name = f"snake-taichi-stop-{uuid.uuid4().hex}"
        self.stopped = False
        self._local: Any = None
        self._local_workers = 0  # the LocalCluster's workers; 0 for any other cluster
        self.client: Any = None

    def __enter__(self) -> Engine:
        from distributed import Client, Event

        self.client = Client(self._make_cluster())
        # all of a local cluster's workers, so that the first cases go out to every
        # one: _slots() counts the workers the client last heard of, and with one
        # the second case of a loaded 2-worker sweep began after the first had ended
        # (3 s of sea_snake); someone else's cluster may still be scaling up
        self.client.wait_for_workers(self._local_workers or 1, timeout=600)
        self.event = Event(self.stop_name, client=self.client)
        return self

    def _make_cluster(self) -> Any:
        if self.scheduler != "local":
            return self.scheduler  # an address: the cluster is someone else's
        if self.cluster.kind == "slurm":
            from dask_jobqueue import SLURMCluster

            opts = dict(self.cluster.slurm)
            jobs = int(opts.pop("jobs", 1))
            cores = int(opts.pop("cores", self.threads))
            self._local = SLURMCluster(
                cores=cores,
                processes=max(1, cores // self.threads),
                memory=opts.pop("memory", "4GB"),
                walltime=opts.pop("walltime", "01:00:00"),
                **opts,
            )
            self._local.scale(jobs=jobs)
            return self._local
        import dask
        from distributed import LocalCluster

        dask.config.set({"distributed.scheduler.allowed-failures": RETRIES})
        n = self.workers or max(1, (os.cpu_count() or 1) // self.threads)
        self._local_workers = n
        self._local = LocalCluster(
            n_workers=n,
            threads_per_worker=1,  # one case at a time per worker; the case has T threads
            processes=True,
            dashboard_address=":8787" if self.dashboard else None,
        )
        return self._local

    def __exit__(self, *exc: Any) -> None:
        if self.client is not None:
            self.client.close()
        if self._local is not None:
            self._local.close()

    def run(
        self, cases: list[Case], case_fn: Callable[[Case], dict[str, Any]] = run_case
    ) -> Iterator[tuple[Case, dict[str, Any]]]:
        """Submit every case, then yield (case, row) as each ends. After SIGINT the
        cases stop, their rows still come, and :attr:`stopped` is set."""
        from distributed import wait

        waiting = [dataclasses.replace(c, stop_event=self.stop_name) for c in cases]
        futures: dict[Any, Case] = {}
        with _Interrupt() as interrupt:
            while waiting or futures:
                # no more cases in flight than workers' threads: a worker holds only the
                # case it runs, so that one lost mid-case costs that case alone a retry
                while waiting and len(futures) < self._slots():
                    case = waiting.pop(0)
                    key = f"{case.id}-{uuid.uuid4().hex[:8]}"
                    futures[self.client.submit(case_fn, case, key=key, retries=RETRIES)] = case
                try:
                    done, _ = wait(list(futures), timeout=0.5, return_when="FIRST_COMPLETED")
                except TimeoutError:  # none ended in the last half second
                    done = set()
                for fut in done:
                    case = futures.pop(fut)
                    yield case, self._row(fut, case)
                if interrupt.received and not self.stopped:
                    self.stopped = True
                    self.event.set()  # the running cases stop, with a checkpoint
                    waiting.clear()  # and those not yet started wait for a rerun

    def _slots(self) -> int:
        """The cluster's worker threads now (at least 1: a cluster still scaling up)."""
        workers = self.client.scheduler_info().get("workers", {})
        return max(1, sum(w.get("nthreads", 1) for w in workers.values()))

    @staticmethod
    def _row(fut: Any, case: Case) -> dict[str, Any]:
        try:
            return fut.result()
        except Exception as err:  # the worker was lost RETRIES + 1 times, or the task broke
            return {"case": case.id, "status": "lost", "exit_code": None, "wall_s": 0.0,
                    "error": f"{type(err).__name__}: {err}"}  # fmt: skip


class _Interrupt:
    """SIGINT as a flag while a study runs (in the main thread only)."""

    def __init__(self) -> None:
        self.received = False
        self._old: Any = None

    def __enter__(self) -> _Interrupt:
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        self.received = True

    def __exit__(self, *exc: Any) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
