"""The optional parts: what each extra is for, and the one-line error when one is missing."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from sensorimotor.errors import SensorimotorError
from sensorimotor.optional import EXTRAS, MissingExtraError, missing_extra, require

ROOT = Path(__file__).resolve().parents[1]

HIDE = (
    "import sys\n"
    "class Hide:\n"
    "    def find_spec(self, name, path=None, target=None):\n"
    "        if name.split('.')[0] == sys.argv[1]:\n"
    "            raise ModuleNotFoundError(f'No module named {name!r}', name=name)\n"
    "sys.meta_path.insert(0, Hide())\n"
)


def test_every_extra_is_declared_in_pyproject() -> None:
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    for e in EXTRAS.values():
        assert any(req.startswith(e.package) for req in extras[e.name]), e.name
    assert extras["all"] == [f"sensorimotor[{','.join(EXTRAS)}]"]


def test_the_error_names_the_extra_and_is_both_ours_and_an_import_error() -> None:
    err = missing_extra("torch", ModuleNotFoundError("No module named 'torch'", name="torch"))
    assert isinstance(err, SensorimotorError) and isinstance(err, ImportError)
    assert str(err) == (
        "torch is not installed (an optional part of sensorimotor, for the encoder-decoder networks of "
        "tatiya2019): pip install 'sensorimotor[torch]'"
    )
    # A package that is there but fails to import says why.
    broken = missing_extra("torch", ImportError("libcudnn.so.9: cannot open shared object file", name="torch._C"))
    assert str(broken).startswith("torch is installed but cannot be imported") and "libcudnn.so.9" in str(broken)
    # An extra of two packages names the one that is missing.
    sk = missing_extra("peers", ModuleNotFoundError("No module named 'sktime'", name="sktime"))
    assert str(sk).startswith("sktime is not installed") and "sensorimotor[peers]" in str(sk)
    with pytest.raises(MissingExtraError, match=r"sensorimotor\[peers\]"):
        require_hidden = missing_extra("peers")
        raise require_hidden
    assert require("dask").__name__ == "distributed"


@pytest.mark.parametrize(
    ("hidden", "statement", "extra"),
    [
        ("torch", "import sensorimotor.models.encoder_decoder", "torch"),
        ("tslearn", "from sensorimotor.tasks.peers import dtw_distances; dtw_distances([[[0.0]], [[1.0]]])", "peers"),
    ],
)
def test_using_a_missing_part_raises_the_error(hidden: str, statement: str, extra: str) -> None:
    code = HIDE + f"{statement}\n"
    run = subprocess.run([sys.executable, "-c", code, hidden], capture_output=True, text=True, check=False)
    assert run.returncode == 1
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith("sensorimotor.optional.MissingExtraError: ") and f"sensorimotor[{extra}]" in last
