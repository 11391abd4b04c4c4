"""The local engine: worker processes on this machine, one episode each at a time.

Each worker is a ``spawn``-ed process (a fresh interpreter that gets
:func:`worker_env` before it imports numpy) joined to the driver by its own
pipe.  The driver sends a worker one episode, waits for its row, and sends
the next; so it always knows which episode each worker is on:

- a worker that dies (``kill -9``, a crash in a simulator's C code) costs
  only its own episode one retry; after ``max_retries`` retries that episode
  is an ``error`` row.  The other workers go on undisturbed.
- an episode that runs longer than ``timeout`` seconds has its worker killed
  and is an ``error`` row naming the timeout; a new worker takes its place.
- when the driver stops (the study is done, Ctrl-C, an error), every worker
  is killed and reaped before :meth:`LocalEngine.run` returns.

``concurrent.futures.ProcessPoolExecutor`` cannot do the first two: a death
breaks the whole pool with no word on whose episode it was, and a running
future cannot be cancelled.

As with any ``spawn`` pool, a script that runs a sweep must do so under
``if __name__ == "__main__":`` (each worker imports the script's module).
"""

from __future__ import annotations

import collections
import contextlib
import multiprocessing
import multiprocessing.connection as mpc
import os
import threading
import time
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from mjsat.errors import SweepFailure
from mjsat.sweep.engine import DEFAULT_TIMEOUT, MAX_RETRIES, Task, lost_row, timeout_message
from mjsat.sweep.worker import run_episode, worker_env

#: How often [s] a worker checks that its driver is still alive.
PARENT_POLL = 1.0
#: Workers in a row that may die before they are ready, before the engine
#: gives up (a worker that cannot even start would otherwise be restarted
#: forever).
MAX_START_FAILURES = 10
#: Seconds a killed worker is given to be reaped.
REAP_TIMEOUT = 5.0


class _Worker:
    """One worker process, its end of the pipe and the task it is on."""

    def __init__(self, context: Any) -> None:
        self.conn, child = context.Pipe(duplex=True)
        self.process = context.Process(
            target=_serve, args=(child, os.getpid(), worker_env()), daemon=True
        )
        self.process.start()
        child.close()
        self.ready = False
        self.task: Task | None = None
        self.deadline = float("inf")

    def send(self, task: Task, timeout: float | None) -> bool:
        """Give it ``task``; False if it has just died (the task is not its)."""
        try:
            self.conn.send(task)
        except OSError:  # a broken pipe: its death is seen at the next poll
            return False
        self.task = task
        self.deadline = time.monotonic() + timeout if timeout else float("inf")
        return True

    def take(self) -> Task | None:
        """The task it was on (now no longer)."""
        task, self.task, self.deadline = self.task, None, float("inf")
        return task

    def kill(self) -> None:
        """Kill and reap the process (SIGKILL: an episode in C code does not
        see SIGTERM)."""
        if self.process.is_alive():
            self.process.kill()
        self.process.join(REAP_TIMEOUT)
        self.conn.close()


class LocalEngine:
    """``workers`` worker processes (default: the CPU count), each episode
    limited to ``timeout`` seconds (None: no limit)."""

    name = "local"

    def __init__(
        self,
        workers: int | None = None,
        max_retries: int = MAX_RETRIES,
        timeout: float | None = DEFAULT_TIMEOUT,
    ) -> None:
        self.workers = workers or os.cpu_count() or 1
        self.max_retries = max_retries
        self.timeout = timeout
        self.context = multiprocessing.get_context("spawn")
        self._start_failures = 0

    def run(self, tasks: Iterable[Task]) -> Iterator[dict[str, Any]]:
        """The rows of ``tasks`` as they complete (see the module docstring)."""
        queue: collections.deque[Task] = collections.deque(tasks)
        deaths: collections.Counter[str] = collections.Counter()
        pool: list[_Worker] = []
        self._start_failures = 0
        with _environment(worker_env()):
            try:
                pool.extend(self._start() for _ in range(min(self.workers, len(queue))))
                while any(w.task for w in pool) or queue:
                    self._wait(pool)
                    for i, w in enumerate(pool):
                        row, gone = self._poll(w, queue, deaths)
                        if gone:  # died, or killed at its timeout
                            w.kill()
                            pool[i] = w = self._start()
                        # its next episode before the row is stored: no worker waits
                        if w.ready and w.task is None and queue and w.send(queue[0], self.timeout):
                            queue.popleft()
                        if row is not None:
                            yield row
            finally:
                for w in pool:
                    w.kill()

    def _start(self) -> _Worker:
        return _Worker(self.context)

    @staticmethod
    def _wait(pool: list[_Worker]) -> None:
        """Block until a worker has something to say, dies, or reaches its
        deadline."""
        deadline = min(w.deadline for w in pool)
        timeout = None if deadline == float("inf") else max(0.0, deadline - time.monotonic())
        handles = [w.conn for w in pool] + [w.process.sentinel for w in pool]
        mpc.wait(handles, timeout)

    def _poll(
        self, w: _Worker, queue: collections.deque[Task], deaths: collections.Counter[str]
    ) -> tuple[dict[str, Any] | None, bool]:
        """(the row worker ``w`` has for the driver, or None; whether ``w``
        is gone).  The row is its episode's, or an ``error`` row when it
        overran the timeout (it is killed here) or died too often."""
        # read before the pipe: a row written just before dying is read first
        alive = w.process.exitcode is None
        try:
            if w.conn.poll():
                message = w.conn.recv()
                if message is None:  # started and ready for work
                    w.ready, self._start_failures = True, 0
                    return None, False
                w.take()
                return message, False
        except (EOFError, OSError):  # the pipe closed: it is dying
            w.process.join(REAP_TIMEOUT)
            alive = False
        if not alive:
            return self._died(w, queue, deaths), True
        if w.task is not None and time.monotonic() >= w.deadline:
            key = w.take()[0]  # type: ignore[index]
            w.kill()
            return lost_row(key, timeout_message(self.timeout)), True
        return None, False

    def _died(
        self, w: _Worker, queue: collections.deque[Task], deaths: collections.Counter[str]
    ) -> dict[str, Any] | None:
        """A dead worker: its episode (if any) is retried, or an error row
        after ``max_retries`` retries."""
        task = w.take()
        if task is None:
            if not w.ready:
                self._start_failures += 1
                if self._start_failures > MAX_START_FAILURES:
                    raise SweepFailure(
                        f"{MAX_START_FAILURES} worker processes in a row died before they "
                        f"started (last exit status {w.process.exitcode})"
                    )
            return None
        key = task[0]
        deaths[key] += 1
        if deaths[key] > self.max_retries:
            died = f"the worker process died {deaths[key]} times running this episode"
            return lost_row(key, died)
        queue.appendleft(task)
        return None


def _serve(conn: mpc.Connection, parent: int, env: Mapping[str, str]) -> None:
    """A worker's life: start up, say so, then run each task it is sent."""
    _init_worker(parent, env)
    conn.send(None)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        conn.send(run_episode(*task))


@contextlib.contextmanager
def _environment(env: Mapping[str, str]) -> Iterator[None]:
    """``env`` set in os.environ while the engine runs, so that every worker
    process starts with it (also those started to replace one); then restored."""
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
    reaches the driver alone, which stops the workers.
    """
    os.environ.update(env)
    os.setsid()
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL)
    os._exit(0)
