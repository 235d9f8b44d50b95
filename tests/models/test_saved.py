from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.models.saved import check_float_arrays, check_keys, check_meta, finish_meta


def test_checks_name_the_key_and_what_was_expected() -> None:
    check_meta({"format": "f/1", "a": 1}, "f/1", ["a"])
    with pytest.raises(ValueError, match="meta\\['format'\\] must be 'f/1'"):
        check_meta({"format": "g/1"}, "f/1", [])
    with pytest.raises(ValueError, match="meta lacks key 'a'"):
        check_meta({"format": "f/1"}, "f/1", ["a"])
    with pytest.raises(ValueError, match="unexpected key 'z'"):
        check_keys({"a": 0, "z": 0}, ["a"])
    with pytest.raises(ValueError, match="lacks key 'b'"):
        check_keys({"a": 0}, ["a", "b"])
    check_float_arrays({"a": np.zeros((2, 3))}, {"a": (2, 3)})
    with pytest.raises(ValueError, match="has shape \\(3,\\), expected \\(2,\\)"):
        check_float_arrays({"a": np.zeros(3)}, {"a": (2,)})
    with pytest.raises(ValueError, match="finite floats"):
        check_float_arrays({"a": np.array([1.0, np.nan])}, {"a": (2,)})


def test_finish_meta_adds_feature_names_and_rejects_non_json() -> None:
    class Est:
        feature_names_in_ = np.array(["x0", "x1"], dtype=object)

    assert finish_meta({"k": 1}, Est())["feature_names_in"] == ["x0", "x1"]
    assert "feature_names_in" not in finish_meta({"k": 1}, object())
    with pytest.raises(TypeError):
        finish_meta({"k": object()}, object())
