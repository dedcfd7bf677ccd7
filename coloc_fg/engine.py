"""Where cells run: in this process, one after another, or on Dask: a local cluster of worker
processes (one per core by default), an existing scheduler (``tcp://host:8786``), or SLURM
jobs (``dask-jobqueue``). The same code path in each case; results do not depend on it, since
every cell is seeded by its own description.

An engine maps a function over items and yields ``(index, outcome)`` as each finishes, the
outcome being the function's result or the exception it raised (the caller decides whether
that stops the work). Use it as a context manager: leaving it cancels what is still running
and shuts the cluster it started.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from .errors import ConfigError

_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
#: Dask's worker defaults that slow cells down, measured here on the sweep's cells (16 s each in
#: a bare process): ``MALLOC_TRIM_THRESHOLD_=65536``, which Dask sets in a worker's
#: environment so that freed memory returns to the system at once, makes every large
#: temporary array a fresh mapping (24 s a cell); the statistical profiler, which samples the
#: task's thread every 10 ms (21-23 s). So local workers get one BLAS thread and nothing else.
QUIET_WORKERS = {"distributed.worker.profile.enabled": False,
                 "distributed.admin.system-monitor.gil.enabled": False,
                 "distributed.nanny.pre-spawn-environ": dict.fromkeys(_THREAD_VARIABLES, 1)}
Outcome = tuple[int, Any]  #: (index of the item, its result or the exception it raised)


class Engine:
    """Runs a function over items in this process, in order (the base of every engine)."""

    def run(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[Outcome]:
        for i, item in enumerate(items):
            try:
                yield i, fn(item)
            except Exception as exc:  # noqa: BLE001 - handed to the caller as the outcome
                yield i, exc

    def close(self) -> None:
        pass

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def describe(self) -> str:
        return "this process"


class DaskEngine(Engine):
    """Runs a function over items as Dask tasks (see the module docstring)."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None,
                 slurm: dict[str, Any] | None = None):
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - a dependency
            raise ConfigError(f"the Dask engine needs dask[distributed] ({exc})") from None
        self.cluster = None
        self.closed = False
        if scheduler is not None:
            try:
                self.client = Client(scheduler, timeout="10s")
            except OSError as exc:
                raise ConfigError(f"--scheduler {scheduler}: cannot reach it ({exc})") from None
            self.where = f"the Dask scheduler at {scheduler}"
        elif slurm is not None:
            try:
                from dask_jobqueue import SLURMCluster
            except ImportError:
                raise ConfigError("--slurm needs dask-jobqueue: pip install "
                                  "'coloc-fg[slurm]'") from None
            options = dict(slurm)
            jobs = options.pop("jobs", workers or 1)
            try:
                self.cluster = SLURMCluster(**options)
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"--slurm: {exc}") from None
            self.cluster.scale(jobs=jobs)
            self.client = Client(self.cluster)
            self.where = f"{jobs} SLURM jobs"
        else:
            n = workers or os.cpu_count() or 1
            # one process a core: each with one BLAS thread, or they would fight for cores;
            # none of the worker defaults that slow cells down (QUIET_WORKERS); a plain Dask
            # cluster made earlier in this process left Dask's MALLOC_TRIM_THRESHOLD_ in its
            # environment (the nanny sets its pre-spawn variables in its own process), which
            # the workers would inherit
            trim = dask.config.get("distributed.nanny.pre-spawn-environ", {}).get(
                "MALLOC_TRIM_THRESHOLD_")
            if trim is not None and os.environ.get("MALLOC_TRIM_THRESHOLD_") == str(trim):
                del os.environ["MALLOC_TRIM_THRESHOLD_"]
            with dask.config.set(QUIET_WORKERS):
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                            dashboard_address=":0",
                                            silence_logs=logging.CRITICAL)
            self.client = Client(self.cluster)
            self.where = f"{n} local worker processes"

    def run(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[Outcome]:
        from distributed import as_completed

        futures = [self.client.submit(fn, item, pure=False) for item in items]
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for future in as_completed(futures):
                i = index[future.key]
                if future.status == "error":
                    yield i, future.exception()
                else:
                    yield i, future.result()
        finally:
            self.client.cancel([f for f in futures if not f.done()])

    def close(self) -> None:
        """Shut the client and the cluster this engine started (once; again is a no-op)."""
        if self.closed:
            return
        self.closed = True
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def describe(self) -> str:
        return self.where


def make_engine(workers: int | None = None, scheduler: str | None = None,
                slurm: dict[str, Any] | None = None) -> Engine:
    """This process for one worker (and no scheduler or SLURM), else Dask."""
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers {workers}: expected at least 1")
    if scheduler is None and slurm is None and (workers or os.cpu_count() or 1) == 1:
        return Engine()
    return DaskEngine(workers, scheduler, slurm)
