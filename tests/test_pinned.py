"""The command line's numbers, pinned: every field of every output equals the
one recorded in tests/data/pinned_cli.json: a float to PIN_RTOL relative (with
the floor PIN_ATOL for values at zero), anything else (a settling time on the
0.05 s grid that is null, a count, a name, a key) exactly.

Kind 3 of the tolerance policy (tests/support.py, tests/README.md): these are
closed-loop outputs through BLAS and MuJoCo, and another BLAS kernel or a
MuJoCo release moves their last bits; ``python -m tests.test_pinned --drift``
prints how far each case is from its pins.  The file was written before the
orchestration layer was redesigned and last regenerated when DeePC's default
solver became the exact KKT map ('auto', numbers moved by <= 2.8e-9
relative); a refactoring that changes any number by more than rounding fails
here.  Regenerate it only for a change that is meant to move numbers, and say
so in the change:

    python -m tests.test_pinned            (from the checkout's root)
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import pytest

from tests.support import PIN_ATOL, PIN_RTOL, run_mjsat

DATA = Path(__file__).parent / "data" / "pinned_cli.json"

#: Command lines (split at spaces) whose --json output is pinned (``score`` reads the
#: file the ``run ... --save`` before it wrote).
CASES = {
    "run-fe-none-impulse": "run --plant fe --controller none --impulse 5 --duration 20",
    "run-fe-pd": "run --plant fe --controller pd --duration 60",
    "run-fe-lyapunov-uncertainty": "run --plant fe --controller lyapunov --scenario uncertainty",
    "run-mujoco-lyapunov": "run --plant mujoco --controller lyapunov",
    "run-fe-lyapunov-params": (
        "run --plant fe --controller lyapunov --scenario noise --param J=800 --reference 0.2"
        " --seed 3 --duration 80"
    ),
    "run-fe-deepc-noise": "run --plant fe --controller deepc --scenario noise --seed 1",
    "run-fe-deepc-nominal-data": (
        "run --plant fe --controller deepc --scenario uncertainty --data-from nominal"
    ),
    "run-fe-deepc-as-written": (
        "run --plant fe --controller deepc --preset as_written --duration 30"
    ),
    "run-fe-lyapunov-save": (
        "run --plant fe --controller lyapunov --duration 40 --save {tmp}/saved.npz"
    ),
    "score-saved": "score {tmp}/saved.npz",
    "validate": "validate",
    "table": "table",
}


def run_case(line: str, tmp: str) -> dict:
    """The parsed --json output of ``mjsat LINE`` (a subprocess), ``{tmp}`` in it the
    folder ``tmp``."""
    argv = [a.replace("{tmp}", tmp) for a in line.split()] + ["--json"]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    out = run_mjsat(*argv, timeout=600, env=env)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def assert_same(actual, expected, path: str = "") -> None:
    """``actual`` equals ``expected`` field by field (floats to PIN_RTOL relative)."""
    if isinstance(expected, dict):
        assert isinstance(actual, dict), path
        missing = set(expected) - set(actual)
        assert not missing, f"{path}: keys {sorted(missing)} are gone"
        for key, value in expected.items():
            assert_same(actual[key], value, f"{path}.{key}")
    elif isinstance(expected, list):
        assert isinstance(actual, list) and len(actual) == len(expected), path
        for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
            assert_same(a, e, f"{path}[{i}]")
    elif isinstance(expected, float) and not isinstance(actual, bool):
        assert isinstance(actual, (int, float)), f"{path}: {actual!r}"
        assert math.isclose(actual, expected, rel_tol=PIN_RTOL, abs_tol=PIN_ATOL), (
            f"{path}: {actual!r} != {expected!r}"
        )
    else:
        assert actual == expected, f"{path}: {actual!r} != {expected!r}"


@pytest.fixture(scope="module")
def pinned() -> dict:
    return json.loads(DATA.read_text())


@pytest.mark.parametrize("name", list(CASES))
def test_output_is_pinned(name, pinned, tmp_path_factory):
    tmp = str(tmp_path_factory.getbasetemp() / "pinned")
    os.makedirs(tmp, exist_ok=True)
    if name == "score-saved" and not os.path.exists(os.path.join(tmp, "saved.npz")):
        run_case(CASES["run-fe-lyapunov-save"], tmp)
    assert_same(run_case(CASES[name], tmp), pinned[name], name)


def leaves(value, path: str = ""):
    """Every (path, float) leaf of a pinned output."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield from leaves(item, f"{path}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from leaves(item, f"{path}[{i}]")
    elif isinstance(value, float):
        yield path, value


def _drift() -> None:  # pragma: no cover
    """Print, per case, the largest relative move of a float from its pin and the
    largest share of the tolerance any float uses: what another BLAS kernel or a
    MuJoCo release moves."""
    import tempfile

    pinned = json.loads(DATA.read_text())
    worst = (0.0, "", 0.0)
    with tempfile.TemporaryDirectory() as tmp:
        for name, args in CASES.items():
            got = dict(leaves(run_case(args, tmp), name))
            moves = [
                (abs(got[p] - v) / abs(v), p, abs(got[p] - v) / (PIN_RTOL * abs(v) + PIN_ATOL))
                for p, v in leaves(pinned[name], name)
                if v and p in got
            ]
            case = max(moves, default=(0.0, name, 0.0))
            share = max((m[2] for m in moves), default=0.0)
            worst = max(worst, (case[0], case[1], share))
            print(f"{name:<28} {case[0]:.2e} at {case[1]}; {share:.1e} of the tolerance")
    print(f"largest relative move {worst[0]:.2e} at {worst[1]}")


def _regenerate() -> None:  # pragma: no cover
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        outputs = {name: run_case(args, tmp) for name, args in CASES.items()}
    DATA.write_text(json.dumps(outputs, indent=1, sort_keys=True) + "\n")
    print(f"wrote {DATA}")


if __name__ == "__main__":  # pragma: no cover
    _drift() if sys.argv[1:] == ["--drift"] else _regenerate()
