"""Run every benchmark at its smoke size and check what it prints.

    python benchmarks/smoke.py [--only NAMES] [--timeout S]
    python benchmarks/smoke.py --check NAME FILE   (a saved output of NAME)
    python benchmarks/smoke.py --selftest

Every script here with a ``__main__`` block is run in a subprocess with
``--smoke`` (or its own ``SMOKE_ARGS``; ``{out}`` in them: the JSON is read
from that file rather than stdout), from the checkout's root, with this
interpreter and environment.  Each declares, as literals read without
importing it, ``KEYS`` (the dotted paths of the keys it documents; ``*``
stands for every item of a list or dict) and, where some may be ``null``,
``OPTIONAL`` (path -> the module whose absence allows the ``null``, or
``None``: always allowed).  ``run.py``'s keys include every ``bench_*.py``
module's.  A script that needs a module this interpreter lacks
(``REQUIRES``) is skipped and said so.

Checked, per script: it exits 0 within the timeout; its stdout is one JSON
object; every key in ``KEYS`` is there (a list under ``*`` not empty);
every number anywhere in it is finite, and ``null`` appears only where
``OPTIONAL`` allows it; its docstring names every part of every key as
``name``; benchmarks/README.md names the script and each of its top-level
keys.  Times are never compared with targets (CI machines are noisy).

Before the scripts, a self-check (all of it with ``--selftest``, nothing
run) shows that the checks catch what they are for: a key removed from a
result built from each script's own ``KEYS``, a NaN, an infinity, a stray
``null``, an empty list, a docstring that misses a key.

Prints one line per script (``ok``, or ``skip`` with the reason) on stdout;
exits 1 with one line per problem on stderr.
"""

from __future__ import annotations

import argparse
import ast
import glob
import importlib.util
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
README = os.path.join(HERE, "README.md")
#: Scripts written elsewhere that may not declare their keys: what they
#: document.  (Their own KEYS, once they have one, wins.)
FALLBACK = {
    "sb3_vec.py": {"KEYS": ("sb3_vec_speedup",), "REQUIRES": ("stable_baselines3",)},
}
#: Wall-time limit of one script [s]: far above a smoke run (seconds), so
#: that only a hang trips it.
TIMEOUT_S = 600.0


@dataclass
class Script:
    """What a benchmark file declares (read from its source)."""

    name: str
    path: str
    doc: str
    keys: tuple[str, ...] | None
    optional: dict[str, str | None] = field(default_factory=dict)
    requires: tuple[str, ...] = ()
    smoke_args: tuple[str, ...] = ("--smoke",)
    #: (file, docstring, keys) to check the docs of: its own, and for
    #: run.py each bench module's (docstring None: not checked).
    docs: list[tuple[str, str | None, tuple[str, ...]]] = field(default_factory=list)
    is_script: bool = False
    fallback: bool = False


# ------------------------------------------------------------ reading
def _literals(tree: ast.Module) -> dict[str, Any]:
    """The module-level NAME = <literal> assignments of ``tree``."""
    out = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target, value = node.targets[0], node.value
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            target, value = node.target, node.value
        else:
            continue
        if isinstance(target, ast.Name):
            try:
                out[target.id] = ast.literal_eval(value)
            except ValueError:
                out[target.id] = _NOT_LITERAL
    return out


_NOT_LITERAL = object()


def _has_main(tree: ast.Module) -> bool:
    """Whether ``tree`` has an ``if __name__ == "__main__":`` block."""
    for node in tree.body:
        if isinstance(node, ast.If) and isinstance(node.test, ast.Compare):
            names = [node.test.left, *node.test.comparators]
            if any(isinstance(n, ast.Name) and n.id == "__name__" for n in names):
                return True
    return False


def read(path: str) -> Script:
    """The declarations of the benchmark file ``path``."""
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), path)
    name = os.path.basename(path)
    lit = {**FALLBACK.get(name, {}), **_literals(tree)}
    keys = lit.get("KEYS")
    script = Script(
        name=name,
        path=path,
        doc=ast.get_docstring(tree) or "",
        keys=None if keys is None or keys is _NOT_LITERAL else tuple(keys),
        optional=dict(lit.get("OPTIONAL", {})),
        requires=tuple(lit.get("REQUIRES", ())),
        smoke_args=tuple(lit.get("SMOKE_ARGS", ("--smoke",))),
        is_script=_has_main(tree),
        fallback=name in FALLBACK and "KEYS" not in _literals(tree),
    )
    if script.keys is not None:
        script.docs.append((name, None if script.fallback else script.doc, script.keys))
    return script


def discover(folder: str = HERE) -> tuple[list[Script], list[str]]:
    """The scripts in ``folder`` (run.py with its modules' keys) and the
    problems found reading them."""
    files = sorted(glob.glob(os.path.join(folder, "*.py")))
    found = {os.path.basename(p): read(p) for p in files if os.path.basename(p) != "smoke.py"}
    problems = []
    for s in found.values():
        if s.keys is None and (s.is_script or s.name.startswith("bench_")):
            problems.append(f"{s.name}: declares no literal KEYS")
    run = found.get("run.py")
    if run is not None and run.keys is not None:
        for module in (s for n, s in found.items() if n.startswith("bench_") and s.keys):
            assert module.keys is not None
            run.keys = run.keys + module.keys
            run.optional.update(module.optional)
            run.docs.append((module.name, module.doc, module.keys))
    return [s for s in found.values() if s.is_script and s.keys is not None], problems


# ------------------------------------------------------------ checking
def _expand(value: Any, parts: list[str], where: str) -> Iterator[tuple[str, Any]]:
    """(concrete path, value) for every match of ``parts`` in ``value``;
    a missing key or an empty ``*`` list yields (path, KeyError)."""
    if not parts:
        yield where, value
        return
    head, rest = parts[0], parts[1:]
    here = f"{where}.{head}" if where else head
    if head == "*":
        items = (
            list(enumerate(value))
            if isinstance(value, list)
            else list(value.items())
            if isinstance(value, dict)
            else None
        )
        if not items:
            yield here, KeyError("is empty or not a list or dict")
            return
        for k, v in items:
            yield from _expand(v, rest, f"{where}.{k}" if where else str(k))
    elif isinstance(value, dict) and head in value:
        yield from _expand(value[head], rest, here)
    else:
        yield here, KeyError("is missing")


def _matches(path: str, pattern: str) -> bool:
    """Whether the concrete dotted ``path`` matches ``pattern`` (``*``: any
    one part)."""
    a, b = path.split("."), pattern.split(".")
    return len(a) == len(b) and all(q in ("*", p) for p, q in zip(a, b, strict=True))


def _installed(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


def _leaves(value: Any, where: str = "") -> Iterator[tuple[str, Any]]:
    """Every leaf of a parsed JSON value with its dotted path."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, f"{where}.{k}" if where else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _leaves(v, f"{where}.{i}" if where else str(i))
    else:
        yield where, value


def check_result(
    result: Any, keys: tuple[str, ...], optional: dict[str, str | None], installed=_installed
) -> list[str]:
    """The problems of one parsed output: missing keys, numbers that are not
    finite, ``null`` where ``optional`` does not allow it."""
    if not isinstance(result, dict):
        return ["the output is not a JSON object"]
    problems = []
    for key in keys:
        for path, value in _expand(result, key.split("."), ""):
            if isinstance(value, KeyError):
                problems.append(f"key {path} {value.args[0]}")
    allowed = [p for p, module in optional.items() if module is None or not installed(module)]
    for path, value in _leaves(result):
        if value is None:
            if not any(_matches(path, p) for p in allowed):
                why = [m for p, m in optional.items() if m and _matches(path, p)]
                note = f" although {why[0]} is installed" if why else ""
                problems.append(f"{path} is null{note}")
        elif isinstance(value, float) and not math.isfinite(value):
            problems.append(f"{path} is {value} (not finite)")
    return problems


def check_docs(script: Script, readme: str) -> list[str]:
    """Each key's parts named in its file's docstring (as ``name``), and
    each top-level key in the file's row of the README's keys table (a
    table row that names the file as `file.py`)."""
    problems = []
    for source, doc, keys in script.docs:
        if doc is not None:
            parts = {p for k in keys for p in k.split(".") if p != "*" and not p.isdigit()}
            for part in sorted(parts):
                if f"``{part}``" not in doc:
                    problems.append(f"docstring of {source} does not name key ``{part}``")
        rows = [
            line for line in readme.splitlines() if line.startswith("|") and f"`{source}`" in line
        ]
        if not rows:
            problems.append(f"benchmarks/README.md has no table row for `{source}`")
            continue
        for top in sorted({k.split(".")[0] for k in keys}):
            if not any(f"`{top}`" in row for row in rows):
                problems.append(f"benchmarks/README.md's row for {source} does not name `{top}`")
    return problems


def parse_output(stdout: str) -> tuple[Any, list[str]]:
    """The one JSON object on ``stdout`` (NaN and Infinity parsed, to be
    reported)."""
    try:
        return json.loads(stdout), []
    except json.JSONDecodeError as e:
        return None, [f"stdout is not one JSON object ({e.msg} at line {e.lineno})"]


def run_script(script: Script, timeout: float) -> tuple[Any, list[str], float]:
    """Run ``script`` at its smoke size: (parsed output, problems, wall s)."""
    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, "out.json")
        args = [a.replace("{out}", out) for a in script.smoke_args]
        cmd = [sys.executable, script.path, *args]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=timeout)
        except subprocess.TimeoutExpired:
            return None, [f"did not finish in {timeout:g} s"], time.perf_counter() - t0
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            last = (proc.stderr.strip().splitlines() or ["(no stderr)"])[-1]
            return None, [f"exit status {proc.returncode}: {last}"], wall
        if out not in args:
            return (*parse_output(proc.stdout), wall)
        if not proc.stdout.strip():
            return None, ["printed no report"], wall
        try:
            with open(out, encoding="utf-8") as f:
                text = f.read()
        except OSError:
            return None, [f"wrote no JSON to {' '.join(args)}"], wall
        return (*parse_output(text), wall)


# ------------------------------------------------------------ self-check
def _synthetic(keys: tuple[str, ...]) -> dict:
    """A result with every key of ``keys`` present (leaves 1.0; ``*`` a
    one-item list)."""
    out: dict = {}
    for key in keys:
        _put(out, key.split("."))
    return out


def _put(node: Any, parts: list[str]) -> None:
    """Make the path ``parts`` exist under ``node`` (see _synthetic)."""
    head, rest = parts[0], parts[1:]
    child = ([] if rest[0] == "*" else {}) if rest else 1.0
    if head == "*":
        if not node:
            node.append(child)
        if rest:
            _put(node[0], rest)
    else:
        node.setdefault(head, child)
        if rest:
            _put(node[head], rest)


def selftest(scripts: list[Script]) -> list[str]:
    """Problems the checks fail to catch (empty: they work)."""
    misses = []

    def expect(name: str, problems: list[str], caught: bool) -> None:
        if bool(problems) != caught:
            misses.append(f"self-check: {name}: {'missed' if caught else 'false alarm'} {problems}")

    keys = ("a.b", "c.*.d", "e")
    optional = {"c.*.d": None, "f": "no_such_module_here", "g": "json"}
    good = {"a": {"b": 1.5}, "c": [{"d": None}, {"d": 2}], "e": "text", "f": None, "g": 3}
    expect("a good result", check_result(good, keys, optional), False)
    for name, change in (
        ("a key removed", lambda r: r["a"].pop("b")),
        ("a NaN", lambda r: r["a"].update(b=float("nan"))),
        ("an infinity in a list", lambda r: r.update(h=[1.0, float("inf")])),
        ("a null that is not optional", lambda r: r["a"].update(b=None)),
        ("a null whose module is installed", lambda r: r.update(g=None)),
        ("an empty list under *", lambda r: r.update(c=[])),
        ("a list item without its key", lambda r: r["c"][1].pop("d")),
    ):
        bad = json.loads(json.dumps(good))
        change(bad)
        expect(name, check_result(bad, keys, optional), True)
    expect("not one JSON object", parse_output('{"a": 1}\n{"b": 2}\n')[1], True)
    doc_script = Script("x.py", "x.py", "Keys: ``a``, ``b``.", ("a.b", "c"))
    doc_script.docs.append(("x.py", doc_script.doc, doc_script.keys or ()))
    row = "| `x.py` | `a`, `c` |"
    expect("a docstring missing a key", check_docs(doc_script, row), True)
    doc_script.docs[0] = ("x.py", "Keys: ``a``, ``b``, ``c``.", ("a.b", "c"))
    expect("a docstring naming every key", check_docs(doc_script, row), False)
    expect("a README row missing a key", check_docs(doc_script, "| `x.py` | `a` |"), True)
    expect("no README row", check_docs(doc_script, "`x.py`: `a`, `c`"), True)
    # Each script's own keys: a synthetic result passes, and loses each key.
    for s in scripts:
        assert s.keys is not None
        result = _synthetic(s.keys)
        expect(f"{s.name}'s keys", check_result(result, s.keys, {}), False)
        for key in s.keys:
            bad = json.loads(json.dumps(result))
            node, parts = bad, key.split(".")
            for part in parts[:-1]:
                node = node[0] if part == "*" else node[part]
            if parts[-1] == "*":
                node.clear()
            else:
                node.pop(parts[-1])
            expect(f"{s.name} without {key}", check_result(bad, s.keys, {}), True)
    return misses


# ------------------------------------------------------------ main
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", metavar="NAMES", help="comma-separated scripts, e.g. run.py")
    parser.add_argument("--timeout", type=float, default=TIMEOUT_S, help="per script [s]")
    parser.add_argument(
        "--check",
        nargs=2,
        metavar=("NAME", "FILE"),
        help="check a saved output FILE of script NAME (e.g. run.py --quick --json) only",
    )
    parser.add_argument("--selftest", action="store_true", help="only the self-check")
    args = parser.parse_args(argv)
    scripts, problems = discover()
    by_name = {s.name: s for s in scripts}
    misses = selftest(scripts)
    if args.selftest or misses:
        for line in misses:
            print(line, file=sys.stderr)
        if not misses:
            print(f"self-check ok ({len(scripts)} scripts' keys)")
        return 1 if misses else 0
    with open(README, encoding="utf-8") as f:
        readme = f.read()
    if args.check:
        name, path = args.check
        if name not in by_name:
            print(f"smoke: unknown script {name!r}; valid: {', '.join(by_name)}", file=sys.stderr)
            return 2
        with open(path, encoding="utf-8") as f:
            result, problems = parse_output(f.read())
        s = by_name[name]
        problems += check_result(result, s.keys or (), s.optional) if result is not None else []
        for line in problems:
            print(f"{name}: {line}", file=sys.stderr)
        if not problems:
            print(f"ok    {name} ({path}): {len(s.keys or ())} keys")
        return 1 if problems else 0
    chosen = scripts
    if args.only:
        names = [n.strip() for n in args.only.split(",")]
        unknown = [n for n in names if n not in by_name]
        if unknown:
            print(
                f"smoke: unknown script {unknown[0]!r}; valid: {', '.join(by_name)}",
                file=sys.stderr,
            )
            return 2
        chosen = [by_name[n] for n in names]
    problems = [f"smoke: {p}" for p in problems]
    t_all = time.perf_counter()
    for s in chosen:
        docs = check_docs(s, readme)
        missing = [m for m in s.requires if not _installed(m)]
        if missing:
            problems += [f"{s.name}: {p}" for p in docs]
            print(f"skip  {s.name}: needs {', '.join(missing)}, not installed here")
            continue
        result, found, wall = run_script(s, args.timeout)
        if result is not None:
            found += check_result(result, s.keys or (), s.optional)
        found += docs
        problems += [f"{s.name}: {p}" for p in found]
        print(f"{'ok  ' if not found else 'FAIL'}  {s.name} ({wall:.1f} s)", flush=True)
    for line in problems:
        print(line, file=sys.stderr)
    print(
        f"smoke: {len(chosen)} scripts in {time.perf_counter() - t_all:.0f} s, "
        f"{len(problems)} problems, load average {os.getloadavg()[0]:.2f}"
    )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
