"""Screening many suspects for one key in one process (``jaxmark detect A.obj B.ply DIR ...``).

:func:`detect_many` loads and tests each suspect in turn and yields one plain dict per
suspect, ready for ``json.dumps``: ``{"path": ..., <the Detection fields>}``, or
``{"path": ..., "error": "<one line>"}`` for a file that could not be loaded or
analysed; a bad file never stops the run. What one process shares across suspects:
the key's derivation (PBKDF2, about 40 ms, done once instead of once a suspect), JAX's
compiled kernels, and the :class:`~jaxmark.scheme.analysis.Analyzer` of a connectivity
(its factorized smoothing operator; see :func:`jaxmark.scheme.watermark.analyzer_for`),
so that attacked copies of one model cost only their analysis.

>>> import tempfile, os, jaxmark
>>> v, f = jaxmark.bumpy_blob(subdivisions=3)
>>> folder = tempfile.mkdtemp()
>>> jaxmark.save_mesh(jaxmark.Mesh(vertices=v, faces=f), os.path.join(folder, "a.obj"))
>>> _ = open(os.path.join(folder, "b.obj"), "w").write("not a mesh")
>>> params = jaxmark.Params(n_patches=3, n_high=8)
>>> rows = list(jaxmark.detect_many([folder], "my secret", params))
>>> [os.path.basename(r["path"]) for r in rows], rows[0]["watermarked"], "error" in rows[1]
(['a.obj', 'b.obj'], False, True)
>>> import shutil; shutil.rmtree(folder)
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from pathlib import Path

from jaxmark.mesh.formats import FORMATS
from jaxmark.mesh.loaders import load_mesh
from jaxmark.scheme.keys import KeyStreams, key_streams
from jaxmark.scheme.params import Params
from jaxmark.scheme.watermark import detect

__all__ = ["detect_many", "expand_paths"]

_EXTENSIONS = " ".join("." + f for f in FORMATS)

# Exceptions whose message is meant for the user as it is; any other gets its type name.
_USER_ERRORS = (ValueError, OSError)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    msg = text.splitlines()[0].strip() if text else ""
    if not msg:
        return type(exc).__name__
    return msg if isinstance(exc, _USER_ERRORS) else f"{type(exc).__name__}: {msg}"


def expand_paths(paths: Iterable[str | os.PathLike[str]]) -> Iterator[tuple[str, str | None]]:
    """The suspects named by ``paths``, in order: ``(path, None)`` for each, or
    ``(path, message)`` for a folder that cannot be listed or holds no mesh file.

    A path that is a folder stands for the regular files directly inside it whose
    extension :func:`~jaxmark.load_mesh` reads (``.obj .ply .off .stl .glb``, any case),
    sorted by name; subfolders are not entered. Any other path is passed through as
    given (a missing file is reported when it is loaded).
    """
    if isinstance(paths, (str, bytes, os.PathLike)):
        paths = [paths]
    for p in paths:
        p = os.fsdecode(p)
        if not os.path.isdir(p):
            yield p, None
            continue
        try:
            names = sorted(
                e.name
                for e in os.scandir(p)
                if e.is_file() and Path(e.name).suffix.lower().lstrip(".") in FORMATS
            )
        except OSError as exc:
            yield p, f"{p}: cannot list the folder: {exc.strerror or exc}"
            continue
        if not names:
            yield p, f"{p}: no mesh files in the folder ({_EXTENSIONS})"
        for name in names:
            yield os.path.join(p, name), None


def detect_many(
    paths: Iterable[str | os.PathLike[str]], key, params: Params | None = None
) -> Iterator[dict]:
    """Blind detection of every suspect in ``paths`` (files or folders) with one key.

    Args:
        paths: mesh files and folders (each folder: its mesh files, sorted by name, not
            recursive; see :func:`expand_paths`); a single path is taken as one.
        key: the secret (str, bytes, int) or :class:`~jaxmark.scheme.keys.KeyStreams`;
            derived once for all suspects.
        params: the scheme's parameters (default ``Params()``), the same for all suspects.

    Returns:
        An iterator of dicts, one per suspect, in order, each made when it is reached:
        ``{"path": str, **Detection.as_dict()}``, or ``{"path": str, "error": str}`` (one
        line) for a file that could not be loaded or analysed, or a folder without mesh
        files. Errors in the key or the parameters raise here, before any file is read.
    """
    params = Params() if params is None else params
    if not isinstance(params, Params):
        raise TypeError(f"params must be a jaxmark.Params, got {type(params).__name__}")
    streams = key if isinstance(key, KeyStreams) else key_streams(key)
    return _detect_each(expand_paths(paths), streams, params)


def _detect_each(items, streams: KeyStreams, params: Params) -> Iterator[dict]:
    for path, problem in items:
        if problem is not None:
            yield {"path": path, "error": problem}
            continue
        try:
            det = detect(load_mesh(path), streams, params)
        except Exception as exc:  # a bad suspect is reported, never ends the run
            yield {"path": path, "error": _one_line(exc)}
            continue
        yield {"path": path, **det.as_dict()}
