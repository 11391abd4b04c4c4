"""docs/check_blocks.py, the script that runs every code block of the documentation in CI.

These test the script on small pages of their own (fast); they never run the documentation's
own blocks, which take minutes (CI's docs job does).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "docs" / "check_blocks.py"

if not SCRIPT.is_file():  # the tests run from an installed wheel, without the checkout
    pytest.skip("docs/check_blocks.py is not beside the tests", allow_module_level=True)


def _load():
    spec = importlib.util.spec_from_file_location("check_blocks", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


check_blocks = _load()

PAGE = """\
# A page

```sh
echo one
```

<!-- no-run: takes an hour -->
```bash
exit 1
```

```toml
a = 1
```

````markdown
```python
not run: inside another block
```
````

  ```python
  x = 1
  ```

```
plain output
```
"""


def _page(root: Path, text: str, name: str = "page.md") -> Path:
    path = root / "docs" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _check(root: Path, page: Path, *args: str) -> int:
    return check_blocks.main(["--root", str(root), "--only", str(page), *args])


def test_blocks_come_with_their_lines_languages_and_markers(tmp_path):
    blocks = check_blocks.extract(_page(tmp_path, PAGE))
    assert [(b.line, b.lang) for b in blocks] == [
        (3, "sh"),
        (8, "bash"),
        (12, "toml"),
        (16, "markdown"),
        (22, "python"),
        (26, ""),
    ]
    assert blocks[0].code == "echo one\n"
    assert blocks[1].no_run == "takes an hour" and blocks[1].kind is None
    assert blocks[3].code.startswith("```python\n")  # a fence inside a longer one is text
    assert blocks[4].code == "x = 1\n" and blocks[4].kind == "python"  # indented, dedented
    assert [b.kind for b in blocks] == ["sh", None, None, None, "python", None]


@pytest.mark.parametrize("marker", ["<!-- no-run -->", "<!-- no-run: -->", "<!-- file: -->"])
def test_a_marker_without_its_reason_or_path_is_refused(tmp_path, capsys, marker):
    page = _page(tmp_path, f"text\n\n{marker}\n```sh\necho hi\n```\n")
    with pytest.raises(check_blocks.MarkerError, match=r"page\.md:3"):
        check_blocks.extract(page)
    assert _check(tmp_path, page) == 2
    assert "page.md:3" in capsys.readouterr().err
    assert check_blocks.main(["--root", str(tmp_path), "--only", str(page), "--list"]) == 2


def test_no_run_is_honoured_and_its_reason_printed(tmp_path, capsys):
    page = _page(tmp_path, "<!-- no-run: needs a GPU -->\n```sh\nexit 1\n```\n\n```sh\ntrue\n```\n")
    assert _check(tmp_path, page) == 0
    out = capsys.readouterr().out
    assert "docs/page.md:2" in out and "no-run: needs a GPU" in out
    assert "1 blocks passed, 0 failed" in out


def test_a_failing_block_is_named_by_file_and_line_and_its_page_stops(tmp_path, capsys):
    page = _page(
        tmp_path, "# T\n\n```sh\ntrue\n```\n\n```sh\necho oops\nfalse\n```\n\n```sh\ntrue\n```\n"
    )
    assert _check(tmp_path, page) == 1
    out = capsys.readouterr().out
    assert "FAILED docs/page.md:7 (sh: exit status 1)" in out
    assert "| oops" in out  # the block's output, to see why
    assert "skipped the 1 later block(s)" in out


def test_python_blocks_share_a_namespace_and_tracebacks_give_page_lines(tmp_path, capsys):
    text = "```python\nx = 1\n```\n\ntext\n\n```python\nprint('x is', x)\nassert x == 2\n```\n"
    page = _page(tmp_path, text)
    assert _check(tmp_path, page) == 1
    out = capsys.readouterr().out
    assert "x is 1" in out  # the second block saw the first one's x
    assert f'File "{page}", line 9' in out and "AssertionError" in out
    assert "FAILED docs/page.md:7 (python: raised)" in out


def test_blocks_run_in_a_copy_of_the_repository(tmp_path, capsys):
    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "a.txt").write_text("from the repository\n")
    text = (
        "<!-- file: out/study.toml -->\n```toml\nname = 'x'\n```\n\n"
        "```sh\ncat studies/a.txt out/study.toml\n"
        'echo new > studies/a.txt\ntest -n "$MJSAT_ROOT"\n```\n'
    )
    page = _page(tmp_path, text)
    assert _check(tmp_path, page) == 0
    out = capsys.readouterr().out
    assert "wrote out/study.toml" in out
    # What a block writes lands in its page's folder, never in the checkout.
    assert (tmp_path / "studies" / "a.txt").read_text() == "from the repository\n"
    assert not (tmp_path / "out").exists()


def test_a_block_past_the_timeout_fails(tmp_path, capsys):
    page = _page(tmp_path, "```sh\nsleep 30\n```\n\n```python\nimport time\ntime.sleep(30)\n```\n")
    assert _check(tmp_path, page, "--timeout", "0.5") == 1
    assert "timed out after 0.5 s" in capsys.readouterr().out
    other = _page(tmp_path, "```python\nimport time\ntime.sleep(30)\n```\n", "other.md")
    assert _check(tmp_path, other, "--timeout", "0.5") == 1
    assert "FAILED docs/other.md:1 (python: timed out after 0.5 s)" in capsys.readouterr().out


def test_snippet_lines_are_replaced_by_the_file(tmp_path):
    (tmp_path / "lib.py").write_text("VALUE = 3\n")
    code = '--8<-- "lib.py"\nprint(VALUE)\n'
    assert check_blocks.expand_snippets(code, tmp_path) == "VALUE = 3\nprint(VALUE)\n"


def test_the_documentation_parses_and_the_readme_test_command_is_not_run():
    pages = check_blocks.pages(ROOT, [])
    assert ROOT / "README.md" in pages and ROOT / "docs" / "guides" / "sweeps.md" in pages
    blocks = {page: check_blocks.extract(page) for page in pages}  # no malformed marker
    readme = [b for b in blocks[ROOT / "README.md"] if "pytest" in b.code]
    assert readme and all(b.no_run for b in readme)  # CI's readme job runs it instead
