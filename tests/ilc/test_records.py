import numpy as np
import pytest

from ilc.records import merge_arrays, split_arrays
from ilcbase.errors import ArtifactError


def test_split_and_merge_round_trip_nested_records():
    record = {"a": np.arange(3.0), "b": {"c": np.eye(2), "d": [np.ones(2), 5]}, "e": "text", "f": None}
    payload, arrays = split_arrays(record, "run")
    assert payload["a"] == {"$array": "run.a"} and sorted(arrays) == ["run.a", "run.b.c", "run.b.d.0"]
    back = merge_arrays(payload, arrays)
    np.testing.assert_array_equal(back["b"]["c"], np.eye(2))
    assert back["b"]["d"][1] == 5 and back["e"] == "text" and back["f"] is None


def test_missing_array_is_an_error():
    with pytest.raises(ArtifactError, match="array 'x.y' is referenced by the payload but not stored"):
        merge_arrays({"y": {"$array": "x.y"}}, {})
