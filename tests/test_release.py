"""What a release ships: one version everywhere, the license, py.typed, and tested floors.

The checks against repository files (pyproject.toml, constraints/) run only when the tests
sit in a checkout; run from an installed wheel, the installed metadata is what is checked.
"""

from __future__ import annotations

import importlib.metadata
import importlib.resources
import os
import re
import subprocess
import sys
import tomllib

import pytest
from packaging.requirements import Requirement
from packaging.version import Version

import mjsat

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PYPROJECT = os.path.join(ROOT, "pyproject.toml")
LOWEST = os.path.join(ROOT, "constraints", "lowest.txt")
#: The extras that CI installs, so the ones constraints/lowest.txt pins.
CI_EXTRAS = ("test", "ray", "parquet", "plot")


def _pyproject() -> dict:
    if not os.path.isfile(PYPROJECT):
        pytest.skip("no checkout beside these tests (run from an installed wheel)")
    with open(PYPROJECT, "rb") as handle:
        return tomllib.load(handle)["project"]


def _installed_from_here() -> None:
    """Skip when the installed metadata is of another version than this checkout's
    (e.g. an editable install of another worktree): comparing them says nothing."""
    if os.path.isfile(PYPROJECT):
        declared = _pyproject()["version"]
        installed = importlib.metadata.version("mjsat")
        if installed != declared:
            pytest.skip(f"installed mjsat {installed} is not this checkout's {declared}")


def test_version_flag_prints_the_installed_version():
    expected = f"mjsat {importlib.metadata.version('mjsat')}"
    assert mjsat.__version__ == importlib.metadata.version("mjsat")
    done = subprocess.run(
        [sys.executable, "-m", "mjsat", "--version"], capture_output=True, text=True, timeout=60
    )
    assert (done.returncode, done.stdout.strip(), done.stderr) == (0, expected, "")


def test_console_script_prints_the_same_version():
    script = os.path.join(os.path.dirname(sys.executable), "mjsat")
    if not os.path.isfile(script):
        pytest.skip(f"no console script beside {sys.executable}")
    # The script imports the installed mjsat, which is not the one under test when
    # these tests run from a checkout beside an install of another copy.
    where = subprocess.run(
        [sys.executable, "-I", "-c", "import mjsat; print(mjsat.__file__)"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=os.path.dirname(script),
    )
    if where.stdout.strip() != mjsat.__file__:
        pytest.skip(f"{script} runs the mjsat at {where.stdout.strip() or '?'}, not this one")
    done = subprocess.run([script, "--version"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0
    assert done.stdout.strip() == f"mjsat {importlib.metadata.version('mjsat')}"


def test_pyproject_is_the_version_source():
    _installed_from_here()
    assert mjsat.__version__ == _pyproject()["version"]


def test_metadata_carries_the_license():
    _installed_from_here()
    meta = importlib.metadata.metadata("mjsat")
    assert meta["License-Expression"] == "Apache-2.0"
    assert meta.get_all("License-File") == ["LICENSE"]
    files = [str(f) for f in importlib.metadata.files("mjsat") or []]
    assert any(f.endswith("LICENSE") for f in files), files


def test_package_ships_py_typed():
    assert importlib.resources.files("mjsat").joinpath("py.typed").is_file()


def _lowest_pins() -> dict[str, Version]:
    if not os.path.isfile(LOWEST):
        pytest.skip("no constraints/ beside these tests (run from an installed wheel)")
    pins = {}
    with open(LOWEST, encoding="utf-8") as handle:
        for line in handle:
            line = line.split("#", 1)[0].strip()
            if line:
                name, _, pinned = line.partition("==")
                pins[_normal(name)] = Version(pinned.strip())
    return pins


def _normal(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def test_lowest_constraints_pin_the_declared_floors():
    """constraints/lowest.txt (what CI's lowest run installs) pins each direct
    dependency at the floor pyproject.toml declares: raising a floor in one file
    and not the other is caught here."""
    project = _pyproject()
    declared = list(project["dependencies"])
    for extra in CI_EXTRAS:
        declared += project["optional-dependencies"][extra]
    floors = {}
    for text in declared:
        req = Requirement(text)
        lower = [Version(s.version) for s in req.specifier if s.operator in (">=", "==")]
        assert len(lower) == 1, f"{text}: give exactly one floor (>= or ==)"
        floors.setdefault(_normal(req.name), set()).add(lower[0])
    pins = _lowest_pins()
    assert {name: {pin} for name, pin in pins.items()} == floors


def test_citation_names_the_released_version():
    version = _pyproject()["version"]
    with open(os.path.join(ROOT, "CITATION.cff"), encoding="utf-8") as handle:
        text = handle.read()
    assert re.findall(r"^version: *(\S+)$", text, flags=re.M) == [version]
