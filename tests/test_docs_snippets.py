"""Every Python example in README.md and docs/*.md runs as written, beside the commands around it.

A block runs in a fresh folder (the current directory), as a reader who follows the page would run
it. A comment line before the block says what it needs: ``<!-- snippet: needs data/cy101 -->``
(the CY101 import the README's commands write; skipped, saying why, without the real datasets) or
``<!-- snippet: skip REASON -->``.
"""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from conftest import REPO_ROOT, shared_data_dir

PAGES = [REPO_ROOT / "README.md", *sorted((REPO_ROOT / "docs").rglob("*.md"))]
_BLOCK = re.compile(
    r"(?:^[ \t]*<!-- snippet: (?P<directive>.*?) -->\n)?"  # what the block needs, if anything
    r"^[ \t]*```python\n(?P<code>.*?)^[ \t]*```",
    re.M | re.S,
)


def _snippets() -> list[tuple[str, str, str]]:
    out = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for m in _BLOCK.finditer(text):
            line = text[: m.start("code")].count("\n")
            out.append(
                (f"{page.relative_to(REPO_ROOT)}:{line}", m.group("directive") or "", textwrap.dedent(m.group("code")))
            )
    return out


SNIPPETS = _snippets()


def test_the_pages_have_python_examples() -> None:
    pages = {where.split(":")[0] for where, _, _ in SNIPPETS}
    assert {"docs/data.md", "docs/own-robot.md", "docs/own-data.md"} <= pages and len(SNIPPETS) >= 6


@pytest.mark.parametrize(("where", "directive", "code"), SNIPPETS, ids=[w for w, _, _ in SNIPPETS])
def test_the_example_runs(
    where: str, directive: str, code: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    if directive.startswith("skip"):
        pytest.skip(f"{where}: {directive.removeprefix('skip').strip()}")
    monkeypatch.chdir(tmp_path)
    if directive == "needs data/cy101":
        shared = shared_data_dir()
        if shared is None:
            pytest.skip("needs the CY101 import (data/cy101): set SENSORIMOTOR_SHARED_DATA or place ../shared/data")
        from sensorimotor.data.importers import import_dataset

        import_dataset("cy101-bins", shared / "cy101-tatiya-bins", tmp_path / "data" / "cy101")
    elif directive:
        pytest.fail(f"{where}: unknown snippet directive {directive!r}")
    exec(compile(code, where, "exec"), {"__name__": "__snippet__"})
