"""Open reports in headless Chromium at phone and desktop widths; fail on what a reader would lose.

Usage: python .ci/browser_check.py REPORT.html [...]  (exit 0: every page fine at every width;
2: no Chromium). The check is tests/report/browser_layout.py's, which the tests use too.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "report"))

from browser_layout import WIDTHS, check_pages, find_chromium  # noqa: E402

if __name__ == "__main__":
    chromium = find_chromium()
    if chromium is None:
        print("browser check: no Chromium on PATH (chromium, chromium-browser, google-chrome); install Debian's "
              "`chromium` package", file=sys.stderr)  # fmt: skip
        sys.exit(2)
    problems = check_pages(sys.argv[1:], chromium=chromium)
    for line in problems:
        print(line, file=sys.stderr)
    print(f"browser check: {len(sys.argv) - 1} page(s) at {' and '.join(f'{w} px' for w in WIDTHS)}: "
          f"{len(problems)} problem(s)")  # fmt: skip
    sys.exit(1 if problems else 0)
