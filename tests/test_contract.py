"""One source for each list in the command-line contract: the plant, controller, scenario
and preset names in ``--help``, in the README's command table and in the docstrings are the
lists in :mod:`mjsat.spec`."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import mjsat.scenarios
from mjsat import cli, plugins, spec

README = Path(__file__).resolve().parent.parent / "README.md"
LISTS = {
    "plant": spec.PLANTS,
    "controller": tuple(plugins.BUILTIN),  # mjsat's own; plug-ins add theirs
    "scenario": spec.SCENARIOS,
    "preset": spec.PRESETS,
    "data-from": spec.DATA_SOURCES,
}


def _command_row(command: str) -> str:
    """The README command table's cell for ``mjsat COMMAND``."""
    if not README.exists():  # the tests run from an installed wheel, without the checkout
        pytest.skip("README.md is not beside the tests")
    for line in README.read_text().splitlines():
        if line.startswith(f"| `mjsat {command} "):
            return line.split("` |")[0].replace("\\|", "|")
    raise AssertionError(f"no row for mjsat {command} in README.md's command table")


@pytest.mark.parametrize("flag", list(LISTS))
def test_readme_run_row_lists_every_choice(flag):
    found = re.search(rf"--{flag} ([\w|]+)", _command_row("run"))
    assert found, f"--{flag} is missing from README's mjsat run row"
    names = [n for n in found.group(1).split("|") if n != "PLUGIN"]  # any plug-in's name
    assert tuple(names) == LISTS[flag]


def test_readme_table_and_modes_rows():
    table = _command_row("table")
    assert f"--plants {','.join(spec.PLANTS)}" in table
    found = re.search(r"--scenarios ([\w,\[\]]+)", table)
    assert found and tuple(re.split(r"[,\[\]]+", found.group(1).strip("[]"))) == spec.SCENARIOS
    assert "--plant " + "|".join(("analytic", *spec.PLANTS)) in _command_row("modes")
    assert "--plant " + "|".join(spec.PLANTS) in _command_row("linearize")


def _help(*command: str) -> str:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return " ".join(sub.choices[command[0]].format_help().split())  # type: ignore[attr-defined]


@pytest.mark.parametrize("flag", list(LISTS))
def test_run_help_names_every_choice(flag):
    text = _help("run")
    assert all(name in text for name in LISTS[flag]), (flag, text)
    written = (cli.one_of(LISTS[flag]), ", ".join(LISTS[flag]), "{" + ",".join(LISTS[flag]) + "}")
    assert any(form in text for form in written), (flag, text)  # the whole list, in order


def test_table_help_names_every_plant_and_scenario():
    text = _help("table")
    assert ",".join(spec.PLANTS) in text and ",".join(spec.SCENARIOS) in text


def test_one_of_reads_as_a_sentence():
    assert cli.one_of(("a",)) == "a"
    assert cli.one_of(("a", "b")) == "a or b"
    assert cli.one_of(("a", "b", "c")) == "a, b or c"


def test_docstrings_name_every_scenario():
    for doc in (spec.RunSpec.__doc__, mjsat.scenarios.__doc__):
        assert doc and all(f"``{name}``" in doc for name in spec.SCENARIOS)
