"""The mesh layer's error and warning, and the helpers that word their messages.

Every problem with a mesh or a mesh file raises :class:`MeshError` with one line that
names the file and the problem; whatever a reader or a writer cannot keep exactly is
said in a :class:`MeshIOWarning`.
"""

from __future__ import annotations

import warnings

__all__ = ["MeshError", "MeshIOWarning", "count_phrase", "one_line", "warn_io"]


class MeshError(ValueError):
    """An invalid mesh or an unreadable mesh file; the message is one line."""


class MeshIOWarning(UserWarning):
    """Something in a file could not be read or written exactly (details in the message)."""


def warn_io(message: str) -> None:
    warnings.warn(message, MeshIOWarning, stacklevel=3)


def count_phrase(k: int, singular: str, plural: str | None = None) -> str:
    return f"{k} {singular if k == 1 else (plural or singular + 's')}"


def one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if len(text) > 200:
        text = text[:197] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
