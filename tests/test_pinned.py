"""The command line's numbers, pinned: every field of every output equals the
one recorded in tests/data/pinned_cli.json to 1e-9 relative.

The file was written before the orchestration layer was redesigned and last
regenerated when DeePC's default solver became the exact KKT map ('auto',
numbers moved by <= 2.8e-9 relative); a refactoring that changes any number
fails here.  Regenerate it only for a
change that is meant to move numbers, and say so in the change:

    python tests/test_pinned.py
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

DATA = Path(__file__).parent / "data" / "pinned_cli.json"

#: Command lines whose --json output is pinned (``score`` reads the file the
#: ``run ... --save`` before it wrote).
CASES = {
    "run-fe-none-impulse": [
        "run",
        "--plant",
        "fe",
        "--controller",
        "none",
        "--impulse",
        "5",
        "--duration",
        "20",
    ],
    "run-fe-pd": ["run", "--plant", "fe", "--controller", "pd", "--duration", "60"],
    "run-fe-lyapunov-uncertainty": [
        "run",
        "--plant",
        "fe",
        "--controller",
        "lyapunov",
        "--scenario",
        "uncertainty",
    ],
    "run-mujoco-lyapunov": ["run", "--plant", "mujoco", "--controller", "lyapunov"],
    "run-fe-lyapunov-params": [
        "run",
        "--plant",
        "fe",
        "--controller",
        "lyapunov",
        "--scenario",
        "noise",
        "--param",
        "J=800",
        "--reference",
        "0.2",
        "--seed",
        "3",
        "--duration",
        "80",
    ],
    "run-fe-deepc-noise": [
        "run",
        "--plant",
        "fe",
        "--controller",
        "deepc",
        "--scenario",
        "noise",
        "--seed",
        "1",
    ],
    "run-fe-deepc-nominal-data": [
        "run",
        "--plant",
        "fe",
        "--controller",
        "deepc",
        "--scenario",
        "uncertainty",
        "--data-from",
        "nominal",
    ],
    "run-fe-deepc-as-written": [
        "run",
        "--plant",
        "fe",
        "--controller",
        "deepc",
        "--preset",
        "as_written",
        "--duration",
        "30",
    ],
    "run-fe-lyapunov-save": [
        "run",
        "--plant",
        "fe",
        "--controller",
        "lyapunov",
        "--duration",
        "40",
        "--save",
        "{tmp}/saved.npz",
    ],
    "score-saved": ["score", "{tmp}/saved.npz"],
    "validate": ["validate"],
    "table": ["table"],
}


def run_case(args: list[str], tmp: str) -> dict:
    """The parsed --json output of ``mjsat ARGS`` (a subprocess)."""
    argv = [a.replace("{tmp}", tmp) for a in args] + ["--json"]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, "-m", "mjsat", *argv], capture_output=True, text=True, timeout=600, env=env
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def assert_same(actual, expected, path: str = "") -> None:
    """``actual`` equals ``expected`` field by field (floats to 1e-9 relative)."""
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
        assert math.isclose(actual, expected, rel_tol=1e-9, abs_tol=1e-12), (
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


def _regenerate() -> None:  # pragma: no cover
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        outputs = {name: run_case(args, tmp) for name, args in CASES.items()}
    DATA.write_text(json.dumps(outputs, indent=1, sort_keys=True) + "\n")
    print(f"wrote {DATA}")


if __name__ == "__main__":  # pragma: no cover
    _regenerate()
