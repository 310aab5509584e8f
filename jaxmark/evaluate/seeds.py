"""The evaluation's seeds and keys, all derived by SHA-256 from the run seed and the
names of what they serve (never from process state), so that a job gives
bit-identical records wherever and whenever it runs.

Trial keys are secrets ``"jaxmark-evaluate/<seed>/<mesh>/<trial>/<attempt>"``
(:func:`trial_secret`); each method derives its own key material from them. Wrong
keys are raw threefry keys (no key derivation) from :func:`derive_seed`
(:func:`raw_key`).
"""

from __future__ import annotations

import hashlib

import numpy as np

__all__ = ["derive_seed", "raw_key", "trial_secret", "wrong_key"]


def derive_seed(*parts) -> int:
    """A 63-bit integer from SHA-256 of the parts joined by ``/`` (stable everywhere)."""
    h = hashlib.sha256("/".join(str(p) for p in parts).encode("utf-8")).digest()
    return int.from_bytes(h[:8], "big") >> 1


def trial_secret(seed: int, mesh: str, trial: int, attempt: int = 0) -> str:
    """The key of trial ``trial`` on ``mesh`` (its ``attempt``-th candidate)."""
    return f"jaxmark-evaluate/{seed}/{mesh}/{trial}/{attempt}"


def raw_key(value: int) -> np.ndarray:
    """A raw threefry key, uint32 (2,), from a 64-bit integer (high word first)."""
    return np.array([(value >> 32) & 0xFFFFFFFF, value & 0xFFFFFFFF], dtype=np.uint32)


def wrong_key(seed: int, mesh: str, attack: str, trial: int, j: int):
    """The j-th wrong key of an attack trial, as the scheme's KeyStreams (a raw key)."""
    from jaxmark.scheme.keys import key_streams

    return key_streams(raw_key(derive_seed(seed, mesh, attack, trial, "wrong", j)))
