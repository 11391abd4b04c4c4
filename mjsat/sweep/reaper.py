"""Kill a tree of processes once the driver that started them has gone.

Run as a script by the Ray engine (``python reaper.py PID ...``, no import
of mjsat) with the pids of the processes of the local cluster it started.
Until its stdin closes -- the driver closed it, or died, even by SIGKILL --
it notes every descendant of those processes (every ``POLL`` seconds);
then it SIGKILLs each one it noted that still runs.  A process is named by
its pid and its start time (field 22 of ``/proc/PID/stat``), so a pid the
kernel has since given to another process is left alone.

A local Ray cluster needs it: its own processes share the driver's fate,
but the dashboard and runtime-env agents that its raylet starts, orphaned,
wait about a minute on the dead cluster before they exit.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

#: Seconds between two looks at the tree.
POLL = 0.25


def stat(pid: int) -> tuple[int, str] | None:
    """(parent pid, start time in clock ticks since boot) of process
    ``pid``, or None if there is no such process."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            fields = handle.read().rsplit(")", 1)[1].split()
        return int(fields[1]), fields[19]
    except (OSError, IndexError, ValueError):
        return None


def children() -> dict[int, list[tuple[int, str]]]:
    """(pid, start time) of the live processes, by parent pid."""
    out: dict[int, list[tuple[int, str]]] = {}
    for name in os.listdir("/proc"):
        if name.isdigit() and (info := stat(int(name))) is not None:
            out.setdefault(info[0], []).append((int(name), info[1]))
    return out


def descendants(known: dict[int, str]) -> dict[int, str]:
    """``known`` (pid -> start time) with every live descendant of its
    processes added."""
    tree = children()
    out = dict(known)
    todo = list(known)
    while todo:
        for pid, start in tree.get(todo.pop(), []):
            if pid not in out:
                out[pid] = start
                todo.append(pid)
    return out


def reap(known: dict[int, str]) -> int:
    """SIGKILL each process of ``known`` (pid -> start time) that still
    runs; the number killed."""
    killed = 0
    for pid, start in known.items():
        info = stat(pid)
        if info is not None and info[1] == start:
            try:
                os.kill(pid, signal.SIGKILL)
                killed += 1
            except OSError:
                pass
    return killed


def main(argv: list[str]) -> None:
    # a Ctrl-C at the terminal is the driver's to handle
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    known = {pid: info[1] for pid in map(int, argv) if (info := stat(pid)) is not None}
    closed = threading.Event()

    def wait_for_eof() -> None:
        sys.stdin.buffer.read()
        closed.set()

    threading.Thread(target=wait_for_eof, daemon=True).start()
    while not closed.wait(POLL):
        known = descendants(known)
    reap(known)


if __name__ == "__main__":
    main(sys.argv[1:])
