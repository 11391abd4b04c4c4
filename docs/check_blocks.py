"""Run every code block of the documentation, so that no guide shows a command that fails.

    python docs/check_blocks.py                    # every block of README.md and docs/**/*.md
    python docs/check_blocks.py --list             # the blocks, what each is, nothing run
    python docs/check_blocks.py --only docs/guides/sweeps.md --timeout 60

What runs: fenced blocks whose language is ``sh``, ``bash`` or ``python``. A page's blocks run
in the page's order, in one temporary folder per page that holds a copy of the repository's
files (so that ``studies/...`` and ``examples/...`` are on hand and nothing a block writes lands
in the checkout; ``MJSAT_ROOT`` names the checkout itself):

- ``sh`` / ``bash``: ``bash -e -o pipefail`` on the block, with this interpreter's ``bin``
  first on ``PATH`` (so ``mjsat`` and ``python`` are the ones of this environment);
- ``python``: this interpreter; the python blocks of a page share one namespace, as a reader
  who pastes them one after another into one session would, and a traceback names the page's
  own line numbers.

An HTML comment on the line just before a block's opening fence says what to do with it:

- ``<!-- no-run: REASON -->``: do not run it (the reason is required, and printed);
- ``<!-- file: PATH -->``: write the block into PATH in the page's folder (e.g. a TOML study
  that the next block runs), whatever its language.

A line ``--8<-- "PATH"`` inside a block (pymdownx.snippets, PATH from the repository's root) is
replaced by that file, as the site shows it. After a block fails, the rest of its page is
skipped (they build on it); the other pages go on. Exit status: 0 when every block that runs
passes, 1 when one fails (each named FILE:LINE), 2 for a malformed marker or bad arguments.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RUN = {"sh": "sh", "bash": "sh", "python": "python"}
FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,})[ \t]*(?P<info>[^`]*)$")
MARKER = re.compile(r"^\s*<!--\s*(?P<kind>no-run|file)\b(?P<colon>\s*:)?(?P<text>.*?)\s*-->\s*$")
SNIPPET = re.compile(r"""^\s*--8<--\s+["'](?P<path>[^"':]+)["']\s*$""")
TAIL = 40  # lines of a failing block's output that are printed


class MarkerError(Exception):
    """A marker comment that cannot be honoured (e.g. a no-run without a reason)."""


@dataclasses.dataclass
class Block:
    path: Path  # the Markdown file
    line: int  # 1-based line of the opening fence
    lang: str  # the fence's language, lower case ("" when none)
    code: str
    no_run: str | None = None  # the reason
    write_to: str | None = None

    @property
    def kind(self) -> str | None:
        """The runner, sh or python, of a block that runs; None for one that does not."""
        if self.no_run is not None or self.write_to is not None:
            return None
        return RUN.get(self.lang)

    def where(self, root: Path) -> str:
        return f"{_rel(self.path, root)}:{self.line}"


def _rel(path: Path, root: Path) -> str:
    try:
        return str(path.resolve().relative_to(root.resolve()))
    except ValueError:
        return str(path)


def extract(path: Path, text: str | None = None) -> list[Block]:
    """The fenced blocks of a Markdown file, each with its line and marker.

    Raises:
        MarkerError: A marker without what it needs (a no-run's reason, a file's path).
    """
    lines = (path.read_text() if text is None else text).splitlines()
    blocks: list[Block] = []
    i = 0
    while i < len(lines):
        opening = FENCE.match(lines[i])
        if not opening:
            i += 1
            continue
        fence, indent = opening["fence"], len(opening["indent"])
        info = opening["info"].strip().lstrip("{").strip()
        lang = re.split(r"[\s{}]", info, maxsplit=1)[0].lstrip(".").lower() if info else ""
        body: list[str] = []
        j = i + 1
        while j < len(lines):
            closing = FENCE.match(lines[j])
            if (
                closing
                and closing["fence"][0] == fence[0]
                and len(closing["fence"]) >= len(fence)
                and not closing["info"].strip()
            ):
                break
            body.append(lines[j][indent:] if lines[j][:indent].strip() == "" else lines[j])
            j += 1
        block = Block(path, i + 1, lang, "\n".join(body) + "\n")
        marker = MARKER.match(lines[i - 1]) if i > 0 else None
        if marker:
            text_ = marker["text"].strip()
            where = f"{path}:{i}"
            if not marker["colon"] or not text_:
                what = "a reason" if marker["kind"] == "no-run" else "a path"
                raise MarkerError(
                    f"{where}: '{marker['kind']}' needs {what}: <!-- "
                    f"{marker['kind']}: {what.split()[-1].upper()} -->"
                )
            if marker["kind"] == "no-run":
                block.no_run = text_
            else:
                block.write_to = text_
        blocks.append(block)
        i = j + 1
    return blocks


def expand_snippets(code: str, root: Path) -> str:
    """Replace each ``--8<-- "PATH"`` line by the file at PATH (from ``root``)."""
    out = []
    for line in code.splitlines(keepends=True):
        found = SNIPPET.match(line)
        out.append((root / found["path"]).read_text() if found else line)
    return "".join(out)


def pages(root: Path, only: list[str]) -> list[Path]:
    if only:
        return [Path(p) if Path(p).is_absolute() else (Path.cwd() / p) for p in only]
    found = [root / "README.md"] if (root / "README.md").is_file() else []
    return found + sorted((root / "docs").rglob("*.md"))


def copy_repository(root: Path, into: Path) -> None:
    """The repository's files (tracked or new, not ignored) copied into ``into``."""
    listed = subprocess.run(
        ["git", "-C", str(root), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        capture_output=True,
    )
    if listed.returncode == 0:
        for name in listed.stdout.decode().split("\0"):
            source = root / name
            if name and source.is_file():  # a tracked file deleted in the work tree is skipped
                (into / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(source, into / name)
    else:  # not a git checkout (e.g. an unpacked sdist)
        shutil.copytree(
            root,
            into,
            dirs_exist_ok=True,
            ignore=shutil.ignore_patterns(".git", ".venv", "__pycache__", "site", "out", "*.rrd"),
        )


# The python blocks of one page run in one interpreter that reads requests on stdin, one JSON
# line each; a block's output goes to its own log file (fds 1 and 2 included, so that C code
# and child processes land there too) and one JSON line of result to the saved stdout.
DRIVER = r"""
import json, os, sys, traceback
report = os.fdopen(os.dup(1), "w")
namespace = {"__name__": "__main__"}
for request in sys.stdin:
    request = json.loads(request)
    log = open(request["log"], "w")
    sys.stdout.flush(); sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    os.dup2(log.fileno(), 1); os.dup2(log.fileno(), 2)
    ok = True
    try:
        # Blank lines before the code: a traceback gives the Markdown file's own line numbers.
        exec(compile("\n" * request["line"] + request["code"], request["file"], "exec"), namespace)
    except SystemExit as error:  # sys.exit() in a block: its status says
        ok = error.code in (None, 0)
        if not ok:
            traceback.print_exception(type(error), error, error.__traceback__.tb_next)
    except BaseException as error:
        ok = False
        traceback.print_exception(type(error), error, error.__traceback__.tb_next)
    sys.stdout.flush(); sys.stderr.flush()
    os.dup2(saved[0], 1); os.dup2(saved[1], 2)
    os.close(saved[0]); os.close(saved[1]); log.close()
    report.write(json.dumps({"ok": ok}) + "\n"); report.flush()
"""


def _kill(process: subprocess.Popen) -> None:
    """End the process and every child it started (e.g. a sweep's workers)."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()


class Python:
    """One page's python interpreter, started at its first python block."""

    def __init__(self, cwd: Path, env: dict[str, str]) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-c", DRIVER],
            cwd=cwd,
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )

    def run(self, block: Block, code: str, log: Path, timeout: float) -> str | None:
        """None when the block passed, else why it failed."""
        request = {"code": code, "line": block.line, "file": str(block.path), "log": str(log)}
        assert self.process.stdin and self.process.stdout
        self.process.stdin.write(json.dumps(request) + "\n")
        self.process.stdin.flush()
        ready, _, _ = select.select([self.process.stdout], [], [], timeout)
        if not ready:
            self.close()
            return f"timed out after {timeout:g} s"
        answer = self.process.stdout.readline()
        if not answer:
            return f"the interpreter exited ({self.process.wait()})"
        return None if json.loads(answer)["ok"] else "raised"

    def close(self) -> None:
        _kill(self.process)


def run_sh(code: str, cwd: Path, env: dict[str, str], log: Path, timeout: float) -> str | None:
    script = cwd.parent / "block.sh"
    script.write_text(code)
    with open(log, "w") as out:
        process = subprocess.Popen(
            ["bash", "-e", "-o", "pipefail", str(script)],
            cwd=cwd,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        try:
            status = process.wait(timeout)
        except subprocess.TimeoutExpired:
            _kill(process)
            return f"timed out after {timeout:g} s"
        finally:
            # A block's leftover background processes are ended with it.
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
    return None if status == 0 else f"exit status {status}"


def environment(root: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    env["MJSAT_ROOT"] = str(root)
    env["MPLBACKEND"] = "Agg"  # figures are written, never shown
    env.pop("PYTHONSTARTUP", None)
    return env


def check_page(
    path: Path, blocks: list[Block], root: Path, timeout: float, keep: bool
) -> tuple[int, list[tuple[Block, str]], int]:
    """Run a page's blocks: how many passed, the failures (block, why), how many were skipped."""
    passed, skipped = 0, 0
    failures: list[tuple[Block, str]] = []
    workdir = Path(tempfile.mkdtemp(prefix="mjsat-docs-"))
    cwd = workdir / "repo"
    cwd.mkdir()
    copy_repository(root, cwd)
    env = environment(root)
    python: Python | None = None
    try:
        for n, block in enumerate(blocks):
            where = block.where(root)
            if block.no_run is not None:
                if block.lang in RUN:
                    print(f"{where:<44} {block.lang:<7} no-run: {block.no_run}")
                continue
            code = expand_snippets(block.code, root)
            if block.write_to is not None:
                target = cwd / block.write_to
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_text(code)
                print(f"{where:<44} {block.lang or '-':<7} wrote {block.write_to}")
                continue
            if block.kind is None:
                continue
            log = workdir / f"block-{n}.log"
            start = time.monotonic()
            if block.kind == "sh":
                why = run_sh(code, cwd, env, log, timeout)
            else:
                if python is None or python.process.poll() is not None:
                    python = Python(cwd, env)
                why = python.run(block, code, log, timeout)
            took = time.monotonic() - start
            if why is None:
                print(f"{where:<44} {block.lang:<7} ok {took:6.1f} s", flush=True)
                passed += 1
                continue
            output = log.read_text(errors="replace").splitlines() if log.exists() else []
            print(f"{where:<44} {block.lang:<7} FAILED ({why}, {took:.1f} s)", flush=True)
            for line in output[-TAIL:]:
                print(f"    | {line}")
            failures.append((block, why))
            skipped = sum(b.kind is not None for b in blocks[n + 1 :])
            if skipped:
                print(f"    skipped the {skipped} later block(s) of {_rel(path, root)}")
            break
    finally:
        if python is not None:
            python.close()
        if keep:
            print(f"    ({_rel(path, root)} ran in {cwd})")
        else:
            shutil.rmtree(workdir, ignore_errors=True)
    return passed, failures, skipped


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--list", action="store_true", help="list the blocks, run none")
    parser.add_argument(
        "--only", action="append", default=[], metavar="FILE", help="check only FILE (repeatable)"
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=300.0,
        metavar="S",
        help="seconds one block may take (default 300)",
    )
    parser.add_argument("--root", type=Path, default=ROOT, help=argparse.SUPPRESS)
    parser.add_argument("--keep", action="store_true", help="keep each page's folder")
    args = parser.parse_args(argv)
    root = args.root.resolve()
    files = pages(root, args.only)
    every: dict[Path, list[Block]] = {}
    for path in files:
        if not path.is_file():
            print(f"check_blocks: no such file: {path}", file=sys.stderr)
            return 2
        try:
            every[path] = extract(path)
        except MarkerError as error:
            print(f"check_blocks: {error}", file=sys.stderr)
            return 2
    if args.list:
        for blocks in every.values():
            for block in blocks:
                if block.lang not in RUN and block.write_to is None:
                    continue
                what = (
                    f"no-run: {block.no_run}"
                    if block.no_run is not None
                    else f"file: {block.write_to}"
                    if block.write_to is not None
                    else "runs"
                )
                print(f"{block.where(root):<44} {block.lang:<7} {what}")
        return 0
    start = time.monotonic()
    passed, skipped, failures = 0, 0, []
    no_run = sum(b.no_run is not None and b.lang in RUN for bs in every.values() for b in bs)
    for path, blocks in every.items():
        if any(b.kind is not None or b.write_to is not None for b in blocks):
            ok, failed, left = check_page(path, blocks, root, args.timeout, args.keep)
            passed, skipped, failures = passed + ok, skipped + left, failures + failed
    took = time.monotonic() - start
    print(
        f"\n{len(every)} files: {passed} blocks passed, {len(failures)} failed, "
        f"{skipped} skipped after a failure, {no_run} not run (no-run); {took:.0f} s"
    )
    for block, why in failures:
        print(f"FAILED {block.where(root)} ({block.lang}: {why})")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
