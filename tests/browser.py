"""Headless Chromium for the browser tests and the documentation's screenshots.

One copy of the launch settings, the loopback-only HTTP server and the page checks, used by
tests/test_browser.py and docs/screenshots.py. Playwright drives Debian's chromium package
(never a browser that ``playwright install`` downloads: the machine has no network for it).
Playwright is imported inside the functions, so this module imports without it and the tests
can skip plainly.
"""

from __future__ import annotations

import contextlib
import functools
import http.server
import json
import math
import os
import re
import sys
import threading
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator
from html.parser import HTMLParser
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from playwright.sync_api import Browser, BrowserContext, Page, Playwright

#: Debian's chromium; MJSAT_CHROMIUM overrides it.
DEFAULT_CHROMIUM = "/usr/bin/chromium"

#: The network is closed: without the background-networking flags Chromium's own requests
#: (component updates, sync, QUIC probes) are refused many at a time and slow it down.
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",  # root in a container: the sandbox needs user namespaces
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

VIEWPORT = {"width": 1280, "height": 900}

#: Loads of a page (navigation, images waited for) give up after this long, in ms.
TIMEOUT_MS = 30_000

#: Any URL but http(s) or ws(s) on a loopback host (a JavaScript regular expression too).
NOT_LOOPBACK = re.compile(r"^(?!(?:https?|wss?)://(?:127\.0\.0\.1|localhost|\[::1\])(?:[:/]|$))")

#: A cell shows its value to 4 significant digits: rounding moves it by at most half a unit
#: in the 4th digit, 5e-4 of the value; the floor covers values that are exactly 0.
SHOWN_RTOL = 5e-4
SHOWN_ATOL = 1e-12

#: What a scorecard cell shows for a null value.
NULL_TEXT = "—"


def chromium_path() -> str:
    """The Chromium binary to launch: $MJSAT_CHROMIUM, else Debian's."""
    return os.environ.get("MJSAT_CHROMIUM") or DEFAULT_CHROMIUM


def launch(playwright: Playwright) -> Browser:
    """Headless Chromium with the settings above."""
    return playwright.chromium.launch(
        executable_path=chromium_path(), headless=True, args=CHROMIUM_ARGS
    )


class Session:
    """A browser context whose requests to anything but loopback are aborted (a page must not
    reach out, and on a closed network it would only wait), with one page reused from URL to
    URL (a new page per URL made a crawl a third slower). ``aborted`` holds the URLs."""

    def __init__(self, browser: Browser) -> None:
        self.aborted: set[str] = set()
        self.context: BrowserContext = browser.new_context(viewport=VIEWPORT)
        self.context.set_default_timeout(TIMEOUT_MS)
        # A pattern, not a function: Playwright's driver matches it, and only the requests
        # that leave loopback come to Python (a function would see every request).
        self.context.route(NOT_LOOPBACK, self._abort)
        self._page: Page | None = None
        self._errors: list[str] = []

    def _abort(self, route) -> None:
        """Abort a request that leaves loopback, and note its URL."""
        self.aborted.add(route.request.url)
        route.abort()

    def _console(self, message) -> None:
        """Note a console error, unless it is the failed load of a request aborted here (our
        doing, not the page's)."""
        url = message.location.get("url")
        if message.type == "error" and url not in self.aborted:
            self._errors.append(f"console: {message.text} ({url})")

    def open(self, url: str) -> tuple[Page, list[str]]:
        """Load ``url`` (until "load") in the session's page; returns the page and a list
        that collects this URL's console errors and uncaught exceptions, now and later."""
        if self._page is None:
            self._page = self.context.new_page()
            self._page.on("console", self._console)
            self._page.on(
                "pageerror", lambda e: self._errors.append(f"uncaught {e.name}: {e.message}")
            )
        self._errors = errors = []
        self._page.goto(url, wait_until="load")
        return self._page, errors

    def close(self) -> None:
        """Close the context and its pages."""
        self.context.close()


class _Handler(http.server.SimpleHTTPRequestHandler):
    """Static files, quietly, and no directory listings: a link to a folder without an
    index.html is a broken link, not a 200 with a listing."""

    # Keep-alive: a page's dozen files over one connection, not one each.
    protocol_version = "HTTP/1.1"

    def list_directory(self, path):
        self.send_error(404, "no index.html")
        return None

    def log_message(self, format, *args) -> None:
        pass


class _Server(http.server.ThreadingHTTPServer):
    """The server of ``serve``: its threads do not hold up the end of a test, and a browser
    that leaves a page while a file is on its way (a broken pipe) is no error."""

    daemon_threads = True

    def handle_error(self, request, client_address) -> None:
        if not isinstance(sys.exc_info()[1], ConnectionError):
            super().handle_error(request, client_address)


@contextlib.contextmanager
def serve(folder: str | os.PathLike) -> Iterator[str]:
    """Serve ``folder`` over HTTP on 127.0.0.1 (a free port) in a thread; yields the base URL
    (ending in "/")."""
    handler = functools.partial(_Handler, directory=os.fspath(folder))
    server = _Server(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()
        thread.join()


def html_pages(folder: str | os.PathLike) -> list[str]:
    """Every *.html file under ``folder``, as sorted POSIX paths relative to it."""
    root = Path(folder)
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*.html"))


# Lazy images load only near the viewport: make them eager, then wait for each to load or
# fail (at most TIMEOUT_MS), and report those that show nothing.
_BROKEN_IMAGES_JS = """async (timeout) => {
    const images = Array.from(document.images);
    for (const img of images) img.loading = "eager";
    const settled = images.map(img => img.complete ? null : new Promise(done => {
        img.addEventListener("load", done); img.addEventListener("error", done);
    }));
    await Promise.race([Promise.all(settled), new Promise(done => setTimeout(done, timeout))]);
    return images.filter(img => !img.complete || img.naturalWidth === 0)
                 .map(img => (img.currentSrc || img.src || "(no src)").slice(0, 200));
}"""


def broken_images(page: Page) -> list[str]:
    """The sources of the page's <img>s that did not load (naturalWidth 0)."""
    return page.evaluate(_BROKEN_IMAGES_JS, TIMEOUT_MS)


# An <a> inside an inline SVG has an SVGAnimatedString for its href.
_LINKS_JS = """() => Array.from(document.querySelectorAll("a[href]"), a =>
    typeof a.href === "string" ? a.href : new URL(a.href.baseVal, document.baseURI).href)"""


def _split(url: str) -> tuple[str, str]:
    """``url`` without its fragment, and the fragment (percent-decoded)."""
    base, _, fragment = url.partition("#")
    return base, urllib.parse.unquote(fragment)


class _Ids(HTMLParser):
    """The ids of an HTML document, and the names of its <a name=...> anchors."""

    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs) -> None:
        for name, value in attrs:
            if value and (name == "id" or (tag == "a" and name == "name")):
                self.ids.add(value)


class LinkChecker:
    """Resolves internal links over HTTP, each target once for the whole crawl."""

    def __init__(self) -> None:
        self._targets: dict[str, tuple[int, set[str] | None]] = {}

    def target(self, url: str) -> tuple[int, set[str] | None]:
        """The HTTP status of ``url`` and, for an HTML page, its ids (None otherwise)."""
        if url not in self._targets:
            try:
                with urllib.request.urlopen(url, timeout=TIMEOUT_MS / 1000) as response:
                    ids = None
                    if response.headers.get_content_type() == "text/html":
                        parser = _Ids()
                        parser.feed(response.read().decode("utf-8", "replace"))
                        ids = parser.ids
                    self._targets[url] = (response.status, ids)
            except urllib.error.HTTPError as e:
                self._targets[url] = (e.code, None)
        return self._targets[url]

    def problems(self, page: Page) -> list[str]:
        """The page's internal links (same origin) whose target is not HTTP 200, or whose
        #fragment is no id of the target page (of the live page, for its own anchors)."""
        here, _ = _split(page.url)
        origin = urllib.parse.urlsplit(here)[:2]
        found, own = [], []
        for href in sorted(set(page.evaluate(_LINKS_JS))):
            if urllib.parse.urlsplit(href)[:2] != origin:
                continue  # mailto:, javascript:, another site
            base, fragment = _split(href)
            if base == here:
                if fragment and fragment != "top":
                    own.append(fragment)
                continue
            status, ids = self.target(base)
            if status != 200:
                found.append(f"link {href}: HTTP {status}")
            elif fragment and ids is not None and fragment not in ids and fragment != "top":
                found.append(f"link {href}: no id {fragment!r} in the target page")
        # The page's own anchors against the live DOM, in one call: it has the ids that the
        # page's scripts add too.
        missing = page.evaluate("ids => ids.filter(id => !document.getElementById(id))", own)
        found += [f"link #{fragment}: no id {fragment!r} on this page" for fragment in missing]
        return found


def check_page(session: Session, url: str, links: LinkChecker) -> list[str]:
    """Everything wrong with the page at ``url``: console errors, uncaught exceptions, images
    that did not load, internal links that do not resolve."""
    page, errors = session.open(url)
    found = [f"image not loaded: {src}" for src in broken_images(page)]
    found += links.problems(page)
    return errors + found


def _shown_number(text: str, field: str) -> float | int:
    """The number a cell shows: thousands separators dropped, a trailing % for a *_pct
    field, a typographic minus read as "-"; an integer stays an int."""
    t = text.strip().replace("\u2212", "-")
    for separator in (",", " ", "\u00a0", "\u2009", "\u202f"):  # 1,234 and 1 234, thin or not
        t = t.replace(separator, "")
    if field.endswith("_pct"):
        t = t.removesuffix("%").rstrip()
    try:
        return int(t)
    except ValueError:
        return float(t)


def _cell_problem(text: str, field: str, value: Any) -> str | None:
    """Why a cell showing ``text`` does not show ``value`` (None when it does)."""
    if value is None:
        return None if text == NULL_TEXT else f"shows {text!r}, the JSON has null"
    if text == NULL_TEXT:
        return f"shows {NULL_TEXT}, the JSON has {value!r}"
    if isinstance(value, (str, bool)):
        return None if text == str(value) else f"shows {text!r}, the JSON has {value!r}"
    try:
        shown = _shown_number(text, field)
    except ValueError:
        return f"shows {text!r}, not a number; the JSON has {value!r}"
    if isinstance(value, int):
        ok = isinstance(shown, int) and shown == value
        return None if ok else f"shows {text!r}, the JSON has the integer {value}"
    if not math.isfinite(value) or not math.isfinite(shown):
        ok = shown == value or (math.isnan(value) and math.isnan(shown))
    else:
        ok = abs(shown - value) <= SHOWN_RTOL * abs(value) + SHOWN_ATOL
    return None if ok else f"shows {text!r}, the JSON has {value!r}"


_CELLS_JS = """() => Array.from(document.querySelectorAll("td[data-row][data-field]"),
    td => [td.dataset.row, td.dataset.field, td.textContent.trim()])"""


def check_scorecard(page: Page, scorecard: dict) -> list[str]:
    """What a loaded scorecard.html shows wrongly against its scorecard.json (``scorecard``).

    The contract: each numeric cell is ``<td data-row="I" data-field="NAME">TEXT</td>``, I an
    index into ``scorecard["rows"]``, NAME a key of that row, TEXT its value to 4 significant
    digits ("—" for null, an integer as an integer); every row has at least one cell; the
    element #gate says "FAILED" when ``scorecard["gate"]["passed"]`` is false and "passed"
    (and not "FAILED") when it is true.
    """
    rows = scorecard["rows"]
    found = []
    shown_rows = set()
    for row, field, text in page.evaluate(_CELLS_JS):
        where = f"cell row {row} {field}"
        if not row.isdigit() or int(row) >= len(rows):
            found.append(f"{where}: no row {row} in the JSON ({len(rows)} rows)")
            continue
        if field not in rows[int(row)]:
            found.append(f"{where}: no field {field!r} in the JSON's row")
            continue
        shown_rows.add(int(row))
        problem = _cell_problem(text, field, rows[int(row)][field])
        if problem:
            found.append(f"{where}: {problem}")
    found += [f"row {i}: no cell shows it" for i in range(len(rows)) if i not in shown_rows]
    found += _gate_problems(page, bool(scorecard["gate"]["passed"]))
    return found


def _gate_problems(page: Page, passed: bool) -> list[str]:
    """What is wrong with the #gate banner for a gate that ``passed`` (or not)."""
    gate = page.query_selector("#gate")
    if gate is None:
        return ["no element with id 'gate'"]
    text = gate.text_content() or ""
    if passed and ("passed" not in text.lower() or "FAILED" in text):
        return [f"#gate says {text.strip()!r} for a gate that passed"]
    if not passed and "FAILED" not in text:
        return [f"#gate says {text.strip()!r} for a gate that FAILED"]
    return []


def load_scorecard(html: str | os.PathLike) -> dict:
    """The scorecard.json beside ``html``."""
    return json.loads((Path(html).parent / "scorecard.json").read_text(encoding="utf-8"))
