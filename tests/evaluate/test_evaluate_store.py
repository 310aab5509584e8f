"""The record store: durable appends, unique keys, NaN as null, recovery from a torn write."""

import json
import math

import numpy as np
import pytest

from jaxmark.evaluate.store import RecordStore, StoreError, as_float, as_float_array


def rec(trial, role="h1", **payload):
    return {"mesh": "m", "attack": "A_similarity", "trial": trial, "role": role, **payload}


def test_append_reload_and_skip_duplicates(tmp_path):
    path = tmp_path / "r.jsonl"
    with RecordStore(path) as st:
        assert st.append(rec(0, d_low=0.9))
        assert st.append(rec(0, "h0_keys", d_low=[0.5, 0.4]))
        assert not st.append(rec(0, d_low=0.1))  # same key: kept the first
        assert len(st) == 2
    with RecordStore(path) as st:
        assert len(st) == 2
        assert st.get(("m", "A_similarity", 0, "h1"))["d_low"] == 0.9
        assert ("m", "A_similarity", 0, "h0_keys") in st
    assert len(path.read_text().splitlines()) == 2


def test_non_finite_written_as_null_and_read_back_as_nan(tmp_path):
    path = tmp_path / "r.jsonl"
    with RecordStore(path) as st:
        st.append(rec(1, d_low=float("nan"), d=np.array([0.5, np.nan, np.inf]), n=np.int64(3)))
    line = path.read_text()
    assert "NaN" not in line and "Infinity" not in line
    r = json.loads(line)  # strict JSON
    assert r["d_low"] is None and r["d"] == [0.5, None, None] and r["n"] == 3
    assert math.isnan(as_float(r["d_low"]))
    np.testing.assert_array_equal(np.isnan(as_float_array(r["d"])), [False, True, True])


def test_torn_last_line_is_dropped_and_truncated(tmp_path):
    path = tmp_path / "r.jsonl"
    with RecordStore(path) as st:
        st.append(rec(0))
        st.append(rec(1))
    good = path.read_bytes()
    path.write_bytes(good + b'{"mesh": "m", "attack": "A_sim')  # killed mid-write
    with RecordStore(path) as st:
        assert st.dropped_partial and len(st) == 2
        assert path.read_bytes() == good
        st.append(rec(2))
    with RecordStore(path) as st:
        assert len(st) == 3 and not st.dropped_partial


def test_complete_json_without_newline_is_also_dropped(tmp_path):
    path = tmp_path / "r.jsonl"
    path.write_text(json.dumps(rec(0)) + "\n" + json.dumps(rec(1)))
    with RecordStore(path) as st:
        assert st.dropped_partial and len(st) == 1


def test_corrupt_middle_line_raises(tmp_path):
    path = tmp_path / "r.jsonl"
    path.write_text(json.dumps(rec(0)) + "\nnot json\n" + json.dumps(rec(1)) + "\n")
    with pytest.raises(StoreError, match="line 2"):
        RecordStore(path)


def test_record_without_key_field_refused(tmp_path):
    with RecordStore(tmp_path / "r.jsonl") as st, pytest.raises(StoreError, match="role"):
        st.append({"mesh": "m", "attack": "a", "trial": 0})
