"""Print the installed packages whose versions differ from a lock file's pins (the canary's report).

    python .ci/lock_diff.py requirements/test.txt
"""

from __future__ import annotations

import re
import sys
from importlib.metadata import distributions
from pathlib import Path

PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)(?:\[[^\]]*\])?==([^\s;\\]+)", re.MULTILINE)


def _name(text: str) -> str:
    return re.sub(r"[-_.]+", "-", text).lower()


def main(lock: str) -> int:
    pinned = {_name(m.group(1)): m.group(2) for m in PIN.finditer(Path(lock).read_text())}
    installed = {_name(d.metadata["Name"]): d.version for d in distributions()}
    rows = [
        f"   {name} {pinned.get(name, '(not locked)')} -> {version}"
        for name, version in sorted(installed.items())
        if pinned.get(name) != version and name not in ("pip", "sensorimotor")
    ]
    print("\n".join(rows) if rows else "   none: the newest versions are the locked ones")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
