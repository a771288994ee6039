"""Where a sweep's cases run: long-lived local worker processes (default) or a Dask distributed cluster.

A worker keeps its plant FMU blocks between cases (:class:`CaseRunner`): one extraction and one instance per FMU
and step, reset with the next case's parameters (``FMI reset``: the instance is as new); a case that fails drops
its instance, the next one starts a fresh one.

Both pools run :class:`Task` s and yield ``(task, Outcome)`` as cases finish, in any order.  A case never stops the
others: an exception is its outcome; a worker that dies while running it (a segfaulting FMU or block) or a case
that runs past its timeout (a hanging one: the worker is killed) gives a failed outcome naming the cause, and the
pool replaces the worker.

* :class:`LocalPool` -- ``workers`` processes (forked where the platform can: the parent's imports are shared);
  each dies with the sweep (``PR_SET_PDEATHSIG`` on Linux, and at the end of its task pipe elsewhere) and ignores
  SIGINT, which the sweep handles.
* :class:`DaskPool` -- the tasks as ``distributed`` futures on a cluster (``--scheduler ADDRESS``).  Each Dask
  worker process keeps its own :class:`CaseRunner` per thread (start workers with ``--nthreads 1``: a case holds
  the GIL).  The results directory must be reachable from the workers at the same path (one machine, or a shared
  file system).  A case that kills its worker comes back as ``KilledWorker`` once the scheduler gives up on it
  (``distributed.scheduler.allowed-failures`` retries); a case that outlives its timeout (counted from when a
  worker starts it; at most as many cases in flight as the cluster has threads) is cancelled and its
  worker restarted.
"""

from __future__ import annotations

import collections
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator

from .scenario import Scenario

__all__ = ["Task", "Outcome", "CaseRunner", "LocalPool", "DaskPool", "run_task"]


@dataclass
class Task:
    """One case to run: its scenario, its result directory (absolute), what to write."""

    index: int
    scenario: Scenario
    case_dir: str
    extra: dict[str, Any] = field(default_factory=dict)
    traces: bool = False
    plots: bool = False
    timeout_s: float = 60.0


@dataclass
class Outcome:
    """How a case ended.  ``written``: its result directory holds its metrics.json (else the sweep records the
    failure)."""

    index: int
    status: str  # ok | flagged | failed
    wall_time_s: float
    error: str | None = None
    written: bool = False


class CaseRunner:
    """Runs cases in one process, keeping the plant blocks between them (module docstring)."""

    def __init__(self, controller_factory: Callable | None = None):
        self.controller_factory = controller_factory
        self._plants: dict[tuple[str, float], Any] = {}

    def run(self, task: Task) -> Outcome:
        from .loop import PlantMismatch
        from .run import run_scenario

        sc = task.scenario
        start = time.perf_counter()
        slot = (os.path.abspath(sc.plant_fmu), sc.step)
        plant = self._plants.pop(slot, None)
        kwargs = dict(controller_factory=self.controller_factory, progress=False, plots=task.plots,
                      trace=task.traces, keep_plant=True, extra=task.extra)
        try:
            try:
                result = run_scenario(sc, task.case_dir, plant=plant, **kwargs)
            except PlantMismatch:
                plant.terminate()
                plant = None
                result = run_scenario(sc, task.case_dir, **kwargs)
        except Exception as e:  # refused before the simulation: nothing was written
            if plant is not None:
                plant.terminate()
            return Outcome(task.index, "failed", time.perf_counter() - start, f"{type(e).__name__}: {e}")
        if result.plant is not None:
            if result.ok:
                self._plants[slot] = result.plant
            else:  # an instance that failed is not trusted with another case
                result.plant.terminate()
        return Outcome(task.index, result.status, time.perf_counter() - start, result.error, True)

    def close(self) -> None:
        for plant in self._plants.values():
            plant.terminate()
        self._plants.clear()


# -- local processes ---------------------------------------------------------------------------------------------

def _die_with_parent(parent: int) -> None:
    """Ask the kernel to SIGKILL this process when its parent dies (Linux); exit if it already has."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:
        os._exit(1)


def _worker_main(conn, parent: int, controller_factory) -> None:
    _die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    runner = CaseRunner(controller_factory)
    try:
        while True:
            try:
                task = conn.recv()
            except (EOFError, OSError):
                break
            if task is None:
                break
            conn.send(runner.run(task))
    finally:
        runner.close()


def _death(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            return f"killed by signal {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exited with status {exitcode}"


class _Worker:
    def __init__(self, ctx, controller_factory):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker_main, args=(child, os.getpid(), controller_factory), daemon=True,
                                   name="cosim-sweep-worker")
        self.process.start()
        child.close()
        self.task: Task | None = None
        self.started = 0.0

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(5)
        self.conn.close()


class LocalPool:
    """``workers`` long-lived local processes (module docstring)."""

    def __init__(self, workers: int, controller_factory: Callable | None = None):
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self.controller_factory = controller_factory
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        self._ctx = multiprocessing.get_context(method)
        self._pool: list[_Worker] = []

    def run(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, Outcome]]:
        from multiprocessing.connection import wait

        pending = collections.deque(tasks)
        while pending or any(w.task for w in self._pool):
            while len(self._pool) < min(self.workers, len(self._pool) + len(pending)):
                self._pool.append(_Worker(self._ctx, self.controller_factory))
            for w in list(self._pool):
                if w.task is None and pending:
                    w.task, w.started = pending.popleft(), time.monotonic()
                    try:
                        w.conn.send(w.task)
                    except OSError:  # it died while idle: the case goes to another worker
                        pending.appendleft(w.task)
                        w.kill()
                        self._pool.remove(w)
            busy = [w for w in self._pool if w.task is not None]
            if not busy:
                continue
            now = time.monotonic()
            timeout = max(0.0, min(w.started + w.task.timeout_s - now for w in busy))
            ready = set(wait([x for w in busy for x in (w.conn, w.process.sentinel)], timeout))
            for w in busy:
                task, outcome = w.task, None
                if w.conn in ready:
                    try:
                        outcome = w.conn.recv()
                    except (EOFError, OSError):
                        outcome = None
                if outcome is not None:
                    w.task = None
                    yield task, outcome
                    continue
                elapsed = time.monotonic() - w.started
                if w.process.sentinel in ready or w.conn in ready:
                    w.process.join(5)
                    why = f"the worker process running it died ({_death(w.process.exitcode)})"
                elif elapsed >= task.timeout_s:
                    why = f"timed out after {task.timeout_s:g} s (the worker was killed)"
                else:
                    continue
                w.kill()
                self._pool.remove(w)
                yield task, Outcome(task.index, "failed", elapsed, why)

    def close(self) -> None:
        """Stop the workers (those still running a case are killed)."""
        for w in self._pool:
            if w.task is None and w.process.is_alive():
                try:
                    w.conn.send(None)
                except OSError:
                    pass
                w.process.join(2)
            w.kill()
        self._pool.clear()


# -- Dask ---------------------------------------------------------------------------------------------------------

_THREAD = threading.local()


def run_task(task: Task, controller_factory: Callable | None = None, started_topic: str | None = None) -> Outcome:
    """Run one case in a Dask worker with the thread's :class:`CaseRunner` (kept between tasks); first log the
    task's key to ``started_topic`` (the sweep's timeout counts from there)."""
    if started_topic:
        from distributed import get_worker

        from . import run  # noqa: F401  (a fresh worker's imports are not the case's time)

        worker = get_worker()
        worker.log_event(started_topic, worker.get_current_task())
    runner = getattr(_THREAD, "runner", None)
    if runner is None or runner.controller_factory is not controller_factory:
        runner = _THREAD.runner = CaseRunner(controller_factory)
    return runner.run(task)


class DaskPool:
    """The tasks on a Dask distributed cluster (module docstring); ``scheduler``: its address or a ``Client``."""

    poll_s = 0.5
    """How often the running tasks are checked against their timeouts (s)."""

    def __init__(self, scheduler, controller_factory: Callable | None = None):
        from distributed import Client

        self._own = not isinstance(scheduler, Client)
        self.client = Client(scheduler, set_as_default=False) if self._own else scheduler
        self.controller_factory = controller_factory

    def run(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, Outcome]]:
        """At most as many cases in flight as the cluster has threads (an interrupted sweep leaves little queued);
        a case's timeout counts from when its worker starts it (its key logged to a topic of this sweep), not from
        its submission: a case may wait for a worker that is being restarted."""
        from distributed import wait

        client = self.client
        topic = f"cosim-sweep-started-{os.getpid()}-{time.time_ns()}"
        pending = collections.deque(tasks)
        running: dict[Any, tuple[Task, float]] = {}  # future -> (task, when its start was seen; inf: not yet)
        while pending or running:
            slots = sum(client.nthreads().values()) - len(running)
            while slots > 0 and pending:
                t = pending.popleft()
                f = client.submit(run_task, t, self.controller_factory, topic, pure=False, retries=0,
                                  key=f"cosim-case-{t.index}-{os.getpid()}-{time.time_ns()}")
                running[f] = (t, math.inf)
                slots -= 1
            if not running:  # no worker yet (or all restarting)
                time.sleep(self.poll_s)
                continue
            try:
                done, _ = wait(list(running), timeout=self.poll_s, return_when="FIRST_COMPLETED")
            except TimeoutError:  # nothing finished within poll_s
                done = set()
            now = time.monotonic()
            started_keys = {key for _, key in client.get_events(topic)}
            for f, (task, started) in list(running.items()):
                if started == math.inf and f.key in started_keys:
                    running[f] = (task, now)
            for f in done:
                task, started = running.pop(f)
                if f.status == "finished":
                    yield task, f.result()
                else:
                    yield task, Outcome(task.index, "failed", max(0.0, now - started), _dask_error(f))
            late = [f for f, (task, started) in running.items() if now - started >= task.timeout_s]
            if not late:
                continue
            where = {key: worker for worker, keys in client.processing().items() for key in keys}
            for f in late:
                task, started = running.pop(f)
                client.cancel([f])
                if f.key in where:
                    try:
                        client.restart_workers([where[f.key]])
                    except Exception:  # the worker is gone already, or restarting is not supported there
                        pass
                yield task, Outcome(task.index, "failed", now - started,
                                    f"timed out after {task.timeout_s:g} s (its Dask worker was restarted)")

    def close(self) -> None:
        if self._own:
            self.client.close()


def _dask_error(future) -> str:
    try:
        exc = future.exception()
    except Exception as e:  # cancelled
        return f"{type(e).__name__}: {e}"
    if type(exc).__name__ == "KilledWorker":
        return f"the case killed its Dask worker(s) ({exc})"
    return f"{type(exc).__name__}: {exc}"
