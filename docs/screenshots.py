"""Screenshots of a scorecard and of the site's leaderboard page, for the documentation.

    python docs/screenshots.py SITE_DIR SCORECARD_DIR [--out docs/img]

SITE_DIR is a built site (``mkdocs build -d SITE_DIR``), SCORECARD_DIR a folder that
``mjsat evaluate ... --out SCORECARD_DIR`` wrote. Writes OUT/scorecard.png (SCORECARD_DIR's
scorecard.html) and OUT/leaderboard.png (SITE_DIR/leaderboard/index.html): PNGs of the
1280x900 viewport, not the full page. Headless Debian chromium through Playwright, launched
as tests/test_browser.py launches it (tests/browser.py); nothing leaves loopback. A page with
a console error or an image that did not load is not shot: the script says why and exits 1.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # tests/browser.py, when run as a script from anywhere

from tests.browser import Session, broken_images, launch, serve  # noqa: E402


def shoot(session: Session, folder: Path, page_path: str, out: Path) -> list[str]:
    """Serve ``folder``, open ``page_path`` in it and write its viewport to ``out``; returns
    what is wrong with the page instead (nothing written) when something is."""
    if not (folder / page_path).is_file():
        return [f"no {folder / page_path}"]
    with serve(folder) as base:
        page, errors = session.open(base + page_path)
        problems = errors + [f"image not loaded: {src}" for src in broken_images(page)]
        if problems:
            return problems
        # Web fonts (the page's own, served here) change the layout when they arrive.
        page.evaluate("() => document.fonts.ready.then(() => true)")
        out.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(out), full_page=False, animations="disabled")
    return []


def main(argv: list[str] | None = None) -> int:
    """Take both screenshots; exit 1 if either page has a problem."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("site", type=Path, help="a built site folder (mkdocs build -d)")
    parser.add_argument("scorecard", type=Path, help="a folder with scorecard.html")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "img")
    args = parser.parse_args(argv)
    from playwright.sync_api import sync_playwright

    shots = [
        (args.scorecard, "scorecard.html", args.out / "scorecard.png"),
        (args.site, "leaderboard/index.html", args.out / "leaderboard.png"),
    ]
    failed = False
    with sync_playwright() as playwright:
        browser = launch(playwright)
        try:
            for folder, page_path, out in shots:
                session = Session(browser)
                problems = shoot(session, folder, page_path, out)
                session.close()
                for problem in problems:
                    print(f"screenshots: {page_path}: {problem}", file=sys.stderr)
                failed |= bool(problems)
                if not problems:
                    print(f"screenshots: wrote {out} ({out.stat().st_size} bytes)")
        finally:
            browser.close()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
