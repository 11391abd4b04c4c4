"""The local engine: a pool of worker processes on this machine.

``concurrent.futures.ProcessPoolExecutor`` with the ``spawn`` start method:
each worker is a fresh interpreter that gets :func:`worker_env` before it
imports numpy.  A worker that dies breaks the whole pool
(``BrokenProcessPool`` on every pending future, with no word on which
episode killed it): the pool is rebuilt and every episode that had not
returned is resubmitted.  An episode caught in two such breaks is rerun
alone, so that a further death is its own; after ``MAX_RETRIES`` deaths it
is an ``error`` row.

As with any ``spawn`` pool, a script that runs a sweep must do so under
``if __name__ == "__main__":`` (each worker imports the script's module).
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import threading
import time
from collections.abc import Iterable, Iterator, Mapping
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from mjsat.sweep.engine import IN_FLIGHT_PER_WORKER, MAX_RETRIES, Task, lost_row
from mjsat.sweep.worker import run_episode, worker_env

#: How often [s] a worker checks that its driver is still alive.
PARENT_POLL = 1.0


class LocalEngine:
    """A process pool of ``workers`` processes (default: the CPU count)."""

    name = "local"

    def __init__(self, workers: int | None = None, max_retries: int = MAX_RETRIES) -> None:
        self.workers = workers or os.cpu_count() or 1
        self.max_retries = max_retries

    def run(self, tasks: Iterable[Task]) -> Iterator[dict[str, Any]]:
        """The rows of ``tasks`` as they complete (see the module docstring)."""
        queue: collections.deque[Task] = collections.deque(tasks)
        alone: collections.deque[Task] = collections.deque()
        deaths: collections.Counter[str] = collections.Counter()
        inflight: dict[cf.Future, Task] = {}
        with _environment(worker_env()):
            pool = self._pool()
            try:
                while queue or alone or inflight:
                    self._submit(pool, inflight, queue, alone)
                    done, _ = cf.wait(inflight, return_when=cf.FIRST_COMPLETED)
                    if any(_broken(f) for f in done):
                        cf.wait(inflight)  # the broken pool fails every pending future
                        done = set(inflight)
                    lost = []
                    for future in done:
                        task = inflight.pop(future)
                        if _broken(future):
                            lost.append(task)
                        elif future.exception() is not None:
                            exc = future.exception()
                            yield lost_row(task[0], f"{type(exc).__name__}: {exc}")
                        else:
                            yield future.result()
                    if lost:
                        pool.shutdown(wait=True)
                        pool = self._pool()
                        yield from self._requeue(lost, deaths, queue, alone)
            finally:
                pool.shutdown(wait=False, cancel_futures=True)

    def _pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_worker,
            initargs=(os.getpid(), worker_env()),
        )

    def _submit(
        self,
        pool: cf.ProcessPoolExecutor,
        inflight: dict[cf.Future, Task],
        queue: collections.deque[Task],
        alone: collections.deque[Task],
    ) -> None:
        """Fill the pool: up to IN_FLIGHT_PER_WORKER tasks per worker, or one
        suspect task alone once every other task has returned."""
        if alone:
            if not inflight:
                task = alone.popleft()
                inflight[pool.submit(run_episode, *task)] = task
            return
        while queue and len(inflight) < IN_FLIGHT_PER_WORKER * self.workers:
            task = queue.popleft()
            inflight[pool.submit(run_episode, *task)] = task

    def _requeue(
        self,
        lost: list[Task],
        deaths: collections.Counter[str],
        queue: collections.deque[Task],
        alone: collections.deque[Task],
    ) -> Iterator[dict[str, Any]]:
        """Resubmit the tasks of a broken pool; error rows for those that
        have now killed their worker more than ``max_retries`` times."""
        for task in lost:
            key = task[0]
            deaths[key] += 1
            if deaths[key] > self.max_retries:
                yield lost_row(
                    key, f"the worker process died {deaths[key]} times running this episode"
                )
            elif deaths[key] >= 2:
                alone.append(task)
            else:
                queue.appendleft(task)


def _broken(future: cf.Future) -> bool:
    return isinstance(future.exception(), BrokenProcessPool)


@contextlib.contextmanager
def _environment(env: Mapping[str, str]) -> Iterator[None]:
    """``env`` set in os.environ while the pool lives, so that every worker
    process starts with it (also those of a rebuilt pool); then restored."""
    saved = {name: os.environ.get(name) for name in env}
    os.environ.update(env)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _init_worker(parent: int, env: Mapping[str, str]) -> None:
    """Worker start-up: the environment, a session of its own, and an exit
    when the driver dies (a driver killed by SIGKILL would otherwise leave
    idle workers behind).

    A session of its own, as Ray's workers have: where the kernel schedules
    by session ("autogroup", the default on desktop Linux), workers left in
    the driver's session share one session's CPU time between them (2
    workers on 2 busy cores ran 20 FE episodes in 1.09-1.25 s, and in
    0.87-0.89 s each in its own session).  A Ctrl-C at the terminal then
    reaches the driver alone, which stops the pool.
    """
    os.environ.update(env)
    os.setsid()
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL)
    os._exit(0)
