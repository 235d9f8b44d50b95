"""The import-format registry: every format is well-formed, and names that are not registered fail loudly."""

from __future__ import annotations

import inspect
import re
import typing

import pytest

from sensorimotor.data.importers import IMPORTERS, Importer, ImporterOption, get_importer, register_importer
from sensorimotor.errors import InvalidOptionError, SensorimotorError

#: Flags of ``sensorimotor data import`` itself, which a format's option must not take.
COMMAND_FLAGS = {"--overwrite", "--json", "--quiet", "--debug", "--help"}
OPTION_KINDS = typing.get_args(typing.get_type_hints(ImporterOption)["kind"])


@pytest.mark.parametrize("name", list(IMPORTERS))
def test_every_importer_is_well_formed(name: str) -> None:
    imp = get_importer(name)
    assert isinstance(imp, Importer) and imp.name == name
    assert re.fullmatch(r"[a-z0-9]+(-[a-z0-9]+)*", name)
    # A summary: one line for `sensorimotor data formats`.
    assert imp.summary.strip() and "\n" not in imp.summary
    assert re.fullmatch(r"sensorimotor\.data\.importers\.\w+:load_\w+", imp.loader)
    loader = imp.load_function()
    params = inspect.signature(loader).parameters
    flags = [o.flag for o in imp.options]
    assert len(set(flags)) == len(flags)
    for option in imp.options:
        assert isinstance(option, ImporterOption)
        assert re.fullmatch(r"--[a-z]+(-[a-z]+)*", option.flag) and option.flag not in COMMAND_FLAGS
        assert option.keyword.isidentifier() and option.help.strip() and "\n" not in option.help
        assert option.kind in OPTION_KINDS
        # The loader takes the option by keyword, with a default (the flag is optional).
        param = params[option.keyword]
        assert param.kind is inspect.Parameter.KEYWORD_ONLY and param.default is not inspect.Parameter.empty


def test_a_flag_shared_by_formats_means_the_same_everywhere() -> None:
    # The command line has one argument per flag, whatever the formats that take it.
    seen: dict[str, ImporterOption] = {}
    for imp in IMPORTERS.values():
        for option in imp.options:
            first = seen.setdefault(option.flag, option)
            assert (first.keyword, first.kind) == (option.keyword, option.kind), option.flag


def test_an_unknown_format_is_one_line_listing_the_formats() -> None:
    for name in ("nope", ["csv-wav"]):
        with pytest.raises(InvalidOptionError) as exc:
            get_importer(name)  # type: ignore[arg-type]
        text = str(exc.value)
        assert "\n" not in text and text.startswith("format=")
        assert all(repr(known) in text for known in IMPORTERS)


def test_a_format_registered_twice_is_an_error() -> None:
    before = dict(IMPORTERS)
    with pytest.raises(SensorimotorError, match="import format 'csv-wav' is registered twice"):
        register_importer(Importer("csv-wav", "another one", "sensorimotor.data.importers.user_csv:load_csv_wav"))
    toy = Importer("toy-format", "a format of the tests", "sensorimotor.data.importers.user_csv:load_csv_wav")
    try:
        assert register_importer(toy) is toy and get_importer("toy-format") is toy
        with pytest.raises(SensorimotorError, match="'toy-format' is registered twice"):
            register_importer(toy)
    finally:
        IMPORTERS.pop("toy-format", None)
    assert dict(IMPORTERS) == before
    with pytest.raises(TypeError):
        register_importer("csv-wav")  # type: ignore[arg-type]
