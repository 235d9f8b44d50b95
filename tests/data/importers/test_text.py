"""The importers' shared text readers: rows as the csv module splits them, and the name check."""

from __future__ import annotations

from pathlib import Path

import pytest

from sensorimotor.data.importers._text import iter_csv_rows
from sensorimotor.data.records import NAME_MAX, check_name
from sensorimotor.errors import DataFormatError


@pytest.mark.parametrize("inside", ["a\nb", "a\r\nb", "a\u2028b", "a\x85b", "a\x0cb", "a\x1eb", "a\rb"])
def test_a_quoted_cell_keeps_what_is_inside_it(tmp_path: Path, inside: str) -> None:
    # str.splitlines() before csv.reader dropped a quoted newline ("a<LF>b" became "ab") and split
    # the row at U+2028, U+0085, \x0c, \x1e: names changed on their way in.
    path = tmp_path / "t.csv"
    path.write_bytes(f'name,value\n"{inside}",1\nplain,2\n'.encode())
    rows = list(iter_csv_rows(path))
    assert [r for _, r in rows] == [["name", "value"], [inside, "1"], ["plain", "2"]]
    assert [n for n, _ in rows][:2] == [1, 2]


@pytest.mark.parametrize("name", ["lift\n", "lift\r", " lift", "l" * (NAME_MAX + 1), "", "_lift", "li/ft"])
def test_a_name_is_checked_whole(name: str) -> None:
    with pytest.raises(DataFormatError, match="expected a name of letters, digits"):
        check_name("behavior", name)


def test_names_that_make_file_names_pass() -> None:
    for name in ("lift", "joint_states.position", "x-1", "l" * NAME_MAX):
        assert check_name("behavior", name) == name
