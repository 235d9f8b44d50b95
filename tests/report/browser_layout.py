"""What a reader loses on a screen: a report opened in headless Chromium at phone and desktop widths.

Shared by ``test_browser.py`` and ``.ci/browser_check.py`` (which runs it on every experiment's
report from the canary's small runs). Each page, with a script that measures it once it has
loaded, is framed at the width under test (headless Chromium's window is at least 500 px wide,
so a phone's 390 px is an ``iframe`` of that width); the frame's measurement is copied into the
outer page, which Chromium's ``--dump-dom`` returns.
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path

#: Widths the pages are read at: a phone's (CSS px) and a desktop's.
WIDTHS = (390, 1280)

_PROBE = """
<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message)));
window.addEventListener('load', () => {
  const W = window.innerWidth, doc = document.documentElement, problems = [];
  if (doc.scrollWidth > W + 1) problems.push(`the page is ${doc.scrollWidth} px wide, the screen ${W} px`);
  const body = document.body.getBoundingClientRect();
  document.querySelectorAll('img').forEach((img, i) => {
    const r = img.getBoundingClientRect();
    if (!img.complete || img.naturalWidth === 0) problems.push(`image ${i + 1} (${img.alt}) did not load`);
    if (r.right > body.right + 1 || r.left < body.left - 1)
      problems.push(`image ${i + 1} (${img.alt}) leaves its column`);
  });
  document.querySelectorAll('table').forEach((t, i) => {
    const cap = t.caption ? t.caption.textContent.slice(0, 60) : '';
    const box = t.closest('.scroll');
    const reach = box ? box.getBoundingClientRect().right : t.getBoundingClientRect().right;
    if (reach > W + 1) problems.push(`table ${i + 1} (${cap}) is cut off at the screen's edge`);
    if (box && box.scrollWidth > box.clientWidth + 1 && getComputedStyle(box).overflowX !== 'auto')
      problems.push(`table ${i + 1} (${cap}) is wider than its box, which does not scroll`);
  });
  window.__errors.forEach(e => problems.push(`script error: ${e}`));
  const out = document.createElement('pre');
  out.id = 'layout-check';
  out.textContent = JSON.stringify({width: W, problems: problems});
  document.body.appendChild(out);
});
</script>
"""


_FRAME = """<!DOCTYPE html><html><body style="margin:0">
<iframe id="page" style="border:0;width:{width}px;height:1200px" srcdoc="{page}"></iframe>
<script>
document.getElementById('page').addEventListener('load', () => setTimeout(() => {{
  const r = document.getElementById('page').contentDocument.getElementById('layout-check');
  const out = document.createElement('pre');
  out.id = 'layout-result';
  out.textContent = r ? r.textContent : '';
  document.body.appendChild(out);
}}, 0));
</script></body></html>
"""


def find_chromium() -> str | None:
    """The Chromium (or Chrome) on PATH, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def page_problems(page: Path, width: int, *, chromium: str, timeout: float = 60.0) -> list[str]:
    """What is wrong with ``page`` at ``width`` px: overflow, cut-off tables, images outside their column, errors."""
    text = page.read_text(encoding="utf-8")
    framed = _FRAME.format(width=width, page=html.escape(text.replace("</head>", _PROBE + "</head>", 1), quote=True))
    with tempfile.TemporaryDirectory() as tmp:
        probe = Path(tmp) / "frame.html"
        probe.write_text(framed, encoding="utf-8")
        cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
               f"--user-data-dir={tmp}/profile", f"--window-size={max(width, 500) + 20},1300",
               "--virtual-time-budget=10000", "--dump-dom", probe.as_uri()]  # fmt: skip
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    found = re.search(r'<pre id="layout-result">(.+?)</pre>', done.stdout, re.S)
    if found is None:
        return [f"{page} at {width} px: Chromium gave no measurement (rc {done.returncode}): {done.stderr[-300:]}"]
    result = json.loads(html.unescape(found.group(1)))
    problems = [f"{page} at {width} px: {p}" for p in result["problems"]]
    if int(result["width"]) != width:
        problems.append(f"{page}: Chromium laid it out {result['width']} px wide, not {width}")
    return problems


def check_pages(pages: Iterable[str | Path], *, chromium: str, widths: Sequence[int] = WIDTHS) -> list[str]:
    """:func:`page_problems` of every page at every width, in one list."""
    return [p for page in pages for w in widths for p in page_problems(Path(page), w, chromium=chromium)]
