"""Where a sweep's tasks run: local worker processes (the default) or a Ray cluster.

Both call :func:`vinum_bt.sweep.task.run_task` on each task in a process of its own
(the simulator is not thread-safe) and hand every :class:`RunRow` to ``on_row`` as it
arrives; both report every task exactly once.

* :class:`LocalExecutor` spawns ``workers`` processes, each running one task at a
  time. A worker that dies (killed, out of memory, a crash in native code) has its
  task run again on a fresh worker, up to ``retries`` more times, then reported as
  ``lost``. Workers die with the driver (Linux: ``PR_SET_PDEATHSIG``), ignore Ctrl-C
  (the driver stops them) and write their output to ``workers.log``.
* :class:`RayExecutor` submits the same function as a Ray task (``num_cpus=1``)
  with Ray's own retries for lost workers (``max_retries``); a task that fails
  after them is reported as ``lost``. ``address`` None starts a local Ray instance
  (``workers`` CPUs); ``auto`` or ``HOST:PORT`` joins a running cluster.
"""

from __future__ import annotations

import collections
import logging
import os
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from vinum_bt.errors import VinumError
from vinum_bt.sweep.results import RunRow
from vinum_bt.sweep.task import Task, lost_row, run_task

__all__ = ["Executor", "LocalExecutor", "RayExecutor", "make_executor"]

OnRow = Callable[[RunRow], None]


class Executor(Protocol):
    """Runs tasks, handing each one's row to ``on_row`` once."""

    def run(self, tasks: Sequence[Task], on_row: OnRow) -> None: ...


def _die_with_parent() -> None:
    """Linux: the kernel kills this worker when the driver dies, even by SIGKILL."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return


def _worker_main(conn: Any, log_path: str | None, parent: int) -> None:
    """A local worker: run (task, attempt) jobs from ``conn`` until None or the driver is gone."""
    _die_with_parent()
    if os.getppid() != parent:  # the driver died before prctl took effect
        return
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if log_path is not None:
        fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.close(fd)
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        task, attempt = job
        row = run_task(task, attempt)
        try:
            conn.send(row)
        except OSError:
            return


@dataclass
class _Worker:
    process: Any
    conn: Any
    job: tuple[Task, int] | None = None


class LocalExecutor:
    """``workers`` spawned processes; a lost worker's task is retried ``retries`` times, then reported lost."""

    def __init__(self, workers: int | None = None, *, retries: int = 2, log_path: str | Path | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.retries = retries
        self.log_path = None if log_path is None else str(log_path)

    def _start(self, ctx: Any) -> _Worker:
        mine, theirs = ctx.Pipe()
        process = ctx.Process(target=_worker_main, args=(theirs, self.log_path, os.getpid()), daemon=True, name="vinum-sweep-worker")
        process.start()
        theirs.close()
        return _Worker(process, mine)

    @staticmethod
    def _receive(worker: _Worker) -> RunRow | None:
        """The worker's row, or None when it died without sending one."""
        try:
            if worker.conn.poll():
                return worker.conn.recv()
        except (EOFError, OSError):
            pass
        return None

    def run(self, tasks: Sequence[Task], on_row: OnRow) -> None:
        import multiprocessing
        from multiprocessing.connection import wait

        ctx = multiprocessing.get_context("spawn")
        queue: collections.deque[tuple[Task, int]] = collections.deque((t, 1) for t in tasks)
        pool: list[_Worker] = []

        def assign(worker: _Worker) -> None:
            if queue:
                worker.job = queue.popleft()
                try:
                    worker.conn.send(worker.job)
                except OSError:  # died between jobs: its sentinel reports it, and the job is retried
                    pass

        try:
            for _ in range(min(self.workers, len(queue))):
                pool.append(self._start(ctx))
                assign(pool[-1])
            while any(w.job is not None for w in pool):
                busy = [w for w in pool if w.job is not None]
                ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
                for worker in busy:
                    if worker.conn not in ready and worker.process.sentinel not in ready:
                        continue
                    row = self._receive(worker)
                    task, attempt = worker.job  # type: ignore[misc]
                    worker.job = None
                    if row is not None:
                        on_row(row)
                        if worker.process.is_alive():
                            assign(worker)
                            continue
                    else:
                        worker.process.join(5)
                        if worker.process.is_alive():  # its pipe broke but it lives on: it must not run anything more
                            worker.process.kill()
                            worker.process.join()
                        if attempt <= self.retries:
                            queue.appendleft((task, attempt + 1))
                        else:
                            on_row(lost_row(task, f"worker process died (exit code {worker.process.exitcode}) on each of {attempt} attempts", attempt))
                    pool.remove(worker)
                    worker.conn.close()
                    if queue:
                        pool.append(self._start(ctx))
                        assign(pool[-1])
        finally:
            for worker in pool:
                try:
                    worker.conn.send(None)
                except OSError:
                    pass
            for worker in pool:
                if worker.job is not None:
                    worker.process.kill()  # interrupted mid-run: its task stays undone, for --resume
                worker.process.join(10)
                if worker.process.is_alive():
                    worker.process.kill()
                    worker.process.join()
                worker.conn.close()


class RayExecutor:
    """The same task function as a Ray task, with Ray's retries for lost workers."""

    def __init__(self, address: str | None = None, workers: int | None = None, *, retries: int = 3) -> None:
        self.address = address
        self.workers = workers
        self.retries = retries

    def _reachable(self) -> None:
        """A HOST:PORT address must answer: Ray itself would retry an unreachable one for minutes."""
        import socket

        if self.address in (None, "auto") or self.address.startswith("ray://"):
            return
        host, _, port = self.address.rpartition(":")
        if not host or not port.isdigit():
            raise VinumError(f"--ray: '{self.address}' is not HOST:PORT", hint="e.g. --ray 10.0.0.5:6379, --ray auto, or --ray alone for a local instance")
        try:
            socket.create_connection((host, int(port)), timeout=5).close()
        except OSError as exc:
            raise VinumError(
                f"--ray: no Ray cluster answers at {self.address} ({exc})", hint="start one with `ray start --head --port PORT` and check the address and the firewall"
            ) from None

    def _init(self, ray: Any) -> bool:
        """Connect (or start a local instance); True when this call started Ray."""
        if ray.is_initialized():
            return False
        self._reachable()
        options: dict[str, Any] = {"log_to_driver": False, "logging_level": logging.WARNING}
        if self.address is None:
            options.update(num_cpus=self.workers or os.cpu_count() or 1, include_dashboard=False)
        else:
            options["address"] = self.address
        try:
            ray.init(**options)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            where = self.address or "a new local instance"
            raise VinumError(
                f"cannot start Ray on {where}: {exc}", hint="start a cluster with `ray start --head` and pass its HOST:PORT (or `auto`); set RAY_AUTH_TOKEN to the cluster's token"
            ) from None
        return True

    def run(self, tasks: Sequence[Task], on_row: OnRow) -> None:
        import ray

        started = self._init(ray)
        remote = ray.remote(num_cpus=1, max_retries=self.retries, retry_exceptions=False)(run_task)
        queue = collections.deque(tasks)
        in_flight = self.workers or len(tasks)
        pending: dict[Any, Task] = {}
        try:
            while queue or pending:
                while queue and len(pending) < in_flight:
                    task = queue.popleft()
                    pending[remote.remote(task)] = task
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    task = pending.pop(ref)
                    try:
                        row = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        row = lost_row(task, f"{type(exc).__name__} after {self.retries} retries: {str(exc).splitlines()[0] if str(exc) else ''}", None)
                    on_row(row)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
            if started:
                ray.shutdown()


def make_executor(workers: int | None, ray: str | None, *, retries: int | None = None, log_path: str | Path | None = None) -> Executor:
    """``ray`` None: local processes; '' a local Ray instance; 'auto' or HOST:PORT a running cluster."""
    if ray is None:
        return LocalExecutor(workers, retries=2 if retries is None else retries, log_path=log_path)
    return RayExecutor(ray or None, workers, retries=3 if retries is None else retries)
