"""The documentation site and a scorecard, as a browser shows them (headless Chromium).

Every page of the built site loads without console errors, shows every image and has no
broken internal link; a scorecard.html shows the numbers of its scorecard.json. The checks
themselves are tested on the hand-made pages in tests/data/browser/, the ones that must fail
included. What they need, and where it comes from:

- playwright (pip) and Debian's chromium (apt-get install chromium; MJSAT_CHROMIUM overrides
  /usr/bin/chromium);
- the site: MJSAT_SITE_DIR, else built here with ``mkdocs build --strict`` from mkdocs.yml;
- a scorecard: MJSAT_SCORECARD (scorecard.html or its folder), else made here with
  ``mjsat evaluate lyapunov --track quick --plants fe``.

A missing piece skips, with its name, unless MJSAT_REQUIRE_BROWSER=1 (CI's docs job): then it
fails.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.browser import (
    LinkChecker,
    Session,
    broken_images,
    check_page,
    check_scorecard,
    chromium_path,
    html_pages,
    launch,
    load_scorecard,
    serve,
)

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data" / "browser"
REQUIRE = os.environ.get("MJSAT_REQUIRE_BROWSER") == "1"


def missing(what: str) -> None:
    """Skip for want of ``what``, or fail under MJSAT_REQUIRE_BROWSER=1."""
    if REQUIRE:
        pytest.fail(f"{what} (and MJSAT_REQUIRE_BROWSER=1)", pytrace=False)
    pytest.skip(what)


def importable(name: str) -> bool:
    """Whether module ``name`` can be imported (without importing it, for a top level one)."""
    try:
        return importlib.util.find_spec(name) is not None
    except ImportError:  # a parent package that is missing
        return False


def run(args: list[str], timeout: float) -> subprocess.CompletedProcess:
    """Run ``python ARGS`` from the checkout, output captured."""
    return subprocess.run(
        [sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


def fail(what: str, done: subprocess.CompletedProcess) -> None:
    """Fail with ``what``, the exit status and the tail of the output of ``done``."""
    tail = (done.stdout + done.stderr)[-3000:]
    pytest.fail(f"{what} (exit {done.returncode}):\n{tail}", pytrace=False)


@pytest.fixture(scope="module")
def browser():
    """One headless Chromium for the whole module."""
    if not importable("playwright"):
        missing("playwright is not importable (pip install playwright)")
    if not os.access(chromium_path(), os.X_OK):
        missing(f"no chromium binary at {chromium_path()} (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = launch(playwright)
        yield chromium
        chromium.close()


@pytest.fixture
def session(browser):
    """A fresh loopback-only context for one test."""
    s = Session(browser)
    yield s
    s.close()


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The built documentation site: MJSAT_SITE_DIR, else built here from mkdocs.yml."""
    given = os.environ.get("MJSAT_SITE_DIR")
    if given:
        if not (Path(given) / "index.html").is_file():
            pytest.fail(f"MJSAT_SITE_DIR={given} has no index.html", pytrace=False)
        return Path(given)
    if not (ROOT / "mkdocs.yml").is_file():
        missing("no built site: MJSAT_SITE_DIR is unset and there is no mkdocs.yml here")
    if not importable("mkdocs"):
        missing("no built site: MJSAT_SITE_DIR is unset and mkdocs is not importable")
    out = tmp_path_factory.mktemp("site")
    done = run(["-m", "mkdocs", "build", "--strict", "-q", "-d", str(out)], timeout=600)
    if done.returncode != 0:
        fail("mkdocs build --strict failed", done)
    return out


@pytest.fixture(scope="module")
def scorecard_html(tmp_path_factory) -> Path:
    """A scorecard.html with its scorecard.json beside it: MJSAT_SCORECARD, else made here by
    ``mjsat evaluate``."""
    given = os.environ.get("MJSAT_SCORECARD")
    if given:
        path = Path(given) / "scorecard.html" if Path(given).is_dir() else Path(given)
        if not path.is_file() or not (path.parent / "scorecard.json").is_file():
            pytest.fail(f"MJSAT_SCORECARD={given}: no scorecard.html and .json", pytrace=False)
        return path
    if not importable("mjsat.evaluate"):
        missing("no scorecard: MJSAT_SCORECARD is unset and mjsat.evaluate is not importable")
    out = tmp_path_factory.mktemp("scorecard")
    args = ["evaluate", "lyapunov", "--track", "quick", "--plants", "fe", "--out", str(out)]
    done = run(["-m", "mjsat", *args], timeout=900)
    # A failed gate may set the exit status: what is checked here is the page it wrote.
    if not all((out / name).is_file() for name in ("scorecard.html", "scorecard.json")):
        fail(f"mjsat {' '.join(args)} wrote no scorecard", done)
    return out / "scorecard.html"


def open_scorecard(session: Session, html: Path) -> list[str]:
    """Everything wrong with ``html`` as a browser shows it, against the JSON beside it."""
    with serve(html.parent) as base:
        page, errors = session.open(base + html.name)
        found = [f"image not loaded: {src}" for src in broken_images(page)]
        found += check_scorecard(page, load_scorecard(html))
        return errors + found


def report(problems: dict[str, list[str]]) -> str:
    """Problems by page, one a line."""
    return "\n".join(f"{page}: {p}" for page, found in problems.items() for p in found)


# The checks, on hand-made pages.


def test_fixture_site_passes(session):
    """Each check passes on pages that are right, external links, a stylesheet outside
    loopback (aborted), lazy images and ids added by a script included."""
    links = LinkChecker()
    with serve(DATA / "site") as base:
        problems = {p: check_page(session, base + p, links) for p in html_pages(DATA / "site")}
    assert list(problems) == ["guide/index.html", "index.html"]
    assert not report(problems), report(problems)
    assert any("fonts.googleapis.com" in url for url in session.aborted)


def test_broken_page_is_reported(session):
    """A missing page, heading, anchor and folder index, a missing image, a console.error
    and an uncaught exception: each is reported, and nothing else."""
    with serve(DATA) as base:
        found = check_page(session, base + "broken.html", LinkChecker())
    expected = [
        "site/nowhere.html: HTTP 404",
        "site/guide/#no-such-heading: no id 'no-such-heading' in the target page",
        "link #absent: no id 'absent' on this page",
        "site/img/: HTTP 404",
        "image not loaded: " + base + "site/img/missing.png",
        "console: boom",
        "uncaught ReferenceError: undefinedFunction is not defined",
        # Chromium reports the image's failed load as a console error too.
        "console: Failed to load resource: the server responded with a status of 404",
    ]
    for text in expected:
        assert sum(text in p for p in found) == 1, (text, found)
    assert len(found) == len(expected), found


def test_scorecard_checker_passes_fixture(session):
    """The hand-made scorecard.html shows its scorecard.json: no problem."""
    assert open_scorecard(session, DATA / "scorecard.html") == []


GOOD = (DATA / "scorecard.html").read_text(encoding="utf-8")


def test_scorecard_checker_reports_wrong_cell(session, tmp_path):
    """The correct page served with row 2's hub_min shown as 2.002 for the JSON's 2.0 (1e-3
    relative, twice what 4 significant digits allow): that cell, and only it, is reported."""
    old, new = '"hub_min">2<', '"hub_min">2.002<'
    assert GOOD.count(old) == 1, old
    (tmp_path / "scorecard_wrong.html").write_text(GOOD.replace(old, new), encoding="utf-8")
    shutil.copy(DATA / "scorecard.json", tmp_path / "scorecard.json")
    found = open_scorecard(session, tmp_path / "scorecard_wrong.html")
    assert found == ["cell row 2 hub_min: shows '2.002', the JSON has 2.0"]


#: Edits of the correct scorecard.html, and the problem each must bring.
WRONG = {
    "a number for null": (
        '"final_error">—<',
        '"final_error">0<',
        "cell row 1 final_error: shows '0', the JSON has null",
    ),
    "null for a number": (
        '"settling_time_s">41.2<',
        '"settling_time_s">—<',
        "cell row 1 settling_time_s: shows —, the JSON has 41.2",
    ),
    "an integer rounded": (
        '"steps">12,000<',
        '"steps">1.2e+04<',
        "cell row 1 steps: shows '1.2e+04', the JSON has the integer 12000",
    ),
    "not a number": (
        '"cost">1,235<',
        '"cost">n/a<',
        "cell row 0 cost: shows 'n/a', not a number; the JSON has 1234.5678",
    ),
    "a row not in the JSON": (
        'data-row="2" data-field="cost"',
        'data-row="3" data-field="cost"',
        "cell row 3 cost: no row 3 in the JSON (3 rows)",
    ),
    "a field not in the JSON": (
        'data-row="2" data-field="cost"',
        'data-row="2" data-field="c"',
        "cell row 2 c: no field 'c' in the JSON's row",
    ),
    "the gate passed": (
        "Gate FAILED",
        "Gate passed",
        "#gate says 'Gate passed: fe/slew-large: settling_time_s 41.2 > 40' for a gate that FAILED",
    ),
    "no gate": ('id="gate"', 'id="banner"', "no element with id 'gate'"),
}


@pytest.mark.parametrize("edit", WRONG, ids=list(WRONG))
def test_scorecard_checker_reports(session, edit):
    """Each edit of the correct page is reported as what it broke, and nothing else."""
    old, new, problem = WRONG[edit]
    assert GOOD.count(old) == 1, old
    page = session.context.new_page()
    page.set_content(GOOD.replace(old, new))
    assert check_scorecard(page, load_scorecard(DATA / "scorecard.html")) == [problem]


def test_scorecard_checker_row_without_cells(session):
    """A row of the JSON that no cell shows is reported; so is a passed gate said FAILED."""
    card = load_scorecard(DATA / "scorecard.html")
    card["rows"].append({"cost": 1.0})
    card["gate"]["passed"] = True
    page = session.context.new_page()
    page.set_content(GOOD)
    assert check_scorecard(page, card) == [
        "row 3: no cell shows it",
        "#gate says 'Gate FAILED: fe/slew-large: settling_time_s 41.2 > 40' for a gate that passed",
    ]


# The real site and a real scorecard.


def test_site(session, site):
    """Every page of the built site (404.html too, as any page): no console error, every
    image shown, every internal link (and its #fragment) resolves."""
    pages = html_pages(site)
    assert "index.html" in pages
    links = LinkChecker()
    with serve(site) as base:
        problems = {p: check_page(session, base + p, links) for p in pages}
    assert not report(problems), report(problems)


def test_scorecard(session, scorecard_html):
    """The scorecard page shows its scorecard.json's numbers and gate, with no console error
    and every figure shown."""
    problems = open_scorecard(session, scorecard_html)
    assert not problems, "\n".join(problems)
