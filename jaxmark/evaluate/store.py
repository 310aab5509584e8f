"""The evaluation's record store: one JSON object a line, appended and fsynced one by one.

A run writes every result as soon as it exists, so that an interrupted run
(Ctrl-C, a killed job, a power cut) loses at most the record being written and
a second run with the same settings does only what is missing.

* A record is a JSON object with the four key fields ``mesh`` (str),
  ``attack`` (str), ``trial`` (int) and ``role`` (str) plus its payload, and
  the watermarking ``method`` that made it (absent in files written before
  there were several methods: :data:`DEFAULT_METHOD`, ``"spheroidal"``). The
  key is ``(mesh, attack, trial, role)`` for the default method, and the same
  with the role written ``"<method>/<role>"`` for any other
  (:func:`method_role`), so that the records of a spheroidal run keep their
  keys and an old file reads as it did. The key is unique: appending a
  record whose key is already stored is a no-op.
* Each append writes one line, then ``flush`` and ``os.fsync``: a record that
  :meth:`RecordStore.append` returned from is on disk.
* Non-finite floats (NaN, +-inf) are written as ``null`` (strict JSON, so that
  any JSON reader can read the file); :func:`as_float_array` and
  :func:`as_float` turn ``null`` back into NaN.
* Opening a file whose last line is incomplete (the process died in the middle
  of a write) drops that line, with the file truncated to its last complete
  record. A malformed line anywhere else is corruption and raises
  :class:`StoreError` naming the line.

Only one process writes the file: the runner's main process (workers return
records, they never write).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_METHOD",
    "KEY_FIELDS",
    "RecordStore",
    "StoreError",
    "as_float",
    "as_float_array",
    "json_ready",
    "method_role",
    "record_key",
    "record_method",
]

KEY_FIELDS = ("mesh", "attack", "trial", "role")
DEFAULT_METHOD = "spheroidal"

Key = tuple[str, str, int, str]


class StoreError(ValueError):
    """The record file cannot be used (corrupt line, missing key field)."""


def record_method(record: dict) -> str:
    """The method of a record: its ``method`` field, :data:`DEFAULT_METHOD` when absent."""
    return str(record.get("method") or DEFAULT_METHOD)


def method_role(method: str, role: str) -> str:
    """The role as it appears in a key: ``role`` for the default method, else
    ``"<method>/<role>"``."""
    return role if method == DEFAULT_METHOD else f"{method}/{role}"


def record_key(record: dict) -> Key:
    """``(mesh, attack, trial, role)`` of a record (role namespaced by its method,
    :func:`method_role`)."""
    try:
        return (
            str(record["mesh"]),
            str(record["attack"]),
            int(record["trial"]),
            method_role(record_method(record), str(record["role"])),
        )
    except KeyError as exc:
        raise StoreError(f"record lacks the key field {exc.args[0]!r}") from None


def json_ready(value: Any) -> Any:
    """JSON-ready copy: numpy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def as_float(value) -> float:
    """A stored scalar as float (``None`` -> NaN)."""
    return math.nan if value is None else float(value)


def as_float_array(values) -> np.ndarray:
    """A stored list as a float64 array ``(n,)`` (``None`` -> NaN)."""
    return np.array([math.nan if v is None else v for v in (values or [])], dtype=np.float64)


class RecordStore:
    """Append-only JSON-lines file of evaluation records, indexed by key.

    Args:
        path: the ``.jsonl`` file (created with its folder if absent).

    ``len(store)``, ``key in store``, ``store.get(key)`` and iteration (records
    in file order) see everything stored, by this process or an earlier one.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._records: dict[Key, dict] = {}
        self.dropped_partial = False
        self._load()
        self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 (held open)

    def _load(self) -> None:
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        good = 0  # byte offset just past the last complete, valid line
        lines = data.split(b"\n")
        for i, line in enumerate(lines):
            last = i == len(lines) - 1
            if last and line == b"":
                break
            try:
                rec = json.loads(line)
                if not isinstance(rec, dict):
                    raise ValueError("not an object")
                key = record_key(rec)
            except (ValueError, StoreError) as exc:
                if last:  # an unterminated final line: a write that did not finish
                    self.dropped_partial = True
                    break
                raise StoreError(f"{self.path}: line {i + 1} is not a record: {exc}") from None
            if last:  # valid JSON but no newline: the write stopped before "\n"
                self.dropped_partial = True
                break
            self._records.setdefault(key, rec)
            good += len(line) + 1
        if good != len(data):
            with open(self.path, "r+b") as fh:
                fh.truncate(good)
                fh.flush()
                os.fsync(fh.fileno())

    def __len__(self) -> int:
        return len(self._records)

    def __contains__(self, key) -> bool:
        return tuple(key) in self._records

    def __iter__(self) -> Iterator[dict]:
        return iter(list(self._records.values()))

    def get(self, key, default=None):
        return self._records.get(tuple(key), default)

    def keys(self) -> set[Key]:
        return set(self._records)

    def append(self, record: dict) -> bool:
        """Write ``record`` durably (line, flush, fsync); False if its key was stored."""
        rec = json_ready(record)
        key = record_key(rec)
        if key in self._records:
            return False
        line = json.dumps(rec, allow_nan=False, separators=(",", ":"))
        self._fh.write(line + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._records[key] = rec
        return True

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()

    def __enter__(self) -> RecordStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
