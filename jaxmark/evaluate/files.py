"""The files of an evaluation's output folder that are not records: the meshes and
their SHA-256, ``run.json`` (the settings a folder's records were made with), the
cache of marked meshes, ``errors.jsonl``, and atomic writes (see
:mod:`jaxmark.evaluate.runner` for the folder's layout)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import sys
import time
import traceback
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from jaxmark.evaluate import trials as T
from jaxmark.evaluate.config import EvalError
from jaxmark.evaluate.store import DEFAULT_METHOD, json_ready

__all__ = [
    "atomic_write_text",
    "baseline_cache_path",
    "cache_path",
    "check_run_file",
    "code_digest",
    "file_sha256",
    "job_cache_path",
    "load_marked",
    "load_meshes",
    "log_error",
    "save_marked",
]


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def load_meshes(paths: Sequence[str]):
    from jaxmark.mesh.loaders import load_mesh

    out = {}
    for p in paths:
        path = Path(p)
        name = path.stem
        if name in out:
            raise EvalError(f"two meshes are named {name!r}; rename one file")
        mesh = load_mesh(path)
        out[name] = (np.asarray(mesh.vertices), np.asarray(mesh.faces), file_sha256(path))
    return out


def atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def code_digest() -> str:
    """SHA-256 (16 hex digits) of the package sources that make the records: every
    ``jaxmark/**/*.py`` except this harness and the CLI."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel.startswith("evaluate/") or rel == "cli.py":
            continue
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


#: Fields that Params no longer has, which run files written before still carry; they
#: never changed a result (``alpha``: see :mod:`jaxmark.scheme.params`).
_LEGACY_PARAMS = ("alpha",)


def _drop_legacy_params(settings) -> None:
    """Remove :data:`_LEGACY_PARAMS` from a stored run's settings (in place)."""
    params = settings.get("params") if isinstance(settings, dict) else None
    if isinstance(params, dict):
        for name in _LEGACY_PARAMS:
            params.pop(name, None)


def check_run_file(out: Path, settings: T.Settings, shas: dict, baselines=None) -> None:
    """Create or check ``run.json``: same settings, mesh files and baseline parameters
    (``baselines``: method -> BaselineMethod), or EvalError.

    A different :func:`code_digest` (the scheme's code changed since the stored
    records were made) is only warned about on stderr: the run goes on, mixing
    records of two versions of the code.
    """
    path = out / "run.json"
    fp = settings.fingerprint()
    meshes = dict(shas)
    code = code_digest()
    if path.exists():
        old = json.loads(path.read_text())
        _drop_legacy_params(old.get("settings"))
        if old.get("settings") != json_ready(fp):
            diff = sorted(k for k in fp if json_ready(fp[k]) != old.get("settings", {}).get(k))
            raise EvalError(
                f"{out} holds a run with other settings ({', '.join(diff)}); "
                "use another --out or the same settings"
            )
        for name, sha in old.get("meshes", {}).items():
            if name in meshes and meshes[name] != sha:
                raise EvalError(f"{out} holds a run on another file named {name!r}")
            meshes.setdefault(name, sha)
        for name, bl in (baselines or {}).items():
            prev = old.get("baselines", {}).get(name)
            if prev is not None and prev != json_ready(dataclasses.asdict(bl.params)):
                raise EvalError(
                    f"{out} holds a {name} run with other parameters; use another --out "
                    "or the same parameters"
                )
        if old.get("code") not in (None, code):
            print(
                f"jaxmark evaluate: warning: the scheme's code changed since {out} was "
                f"started (code digest {old.get('code')} -> {code}); the stored records "
                "stay as they are. Use another --out for a clean run.",
                file=sys.stderr,
            )
    doc = {"settings": json_ready(fp), "meshes": meshes, "code": code}
    known = dict(old.get("baselines", {})) if path.exists() else {}
    for name, bl in (baselines or {}).items():
        known[name] = json_ready(dataclasses.asdict(bl.params))
    if known:
        doc["baselines"] = known
    atomic_write_text(path, json.dumps(doc, indent=1))


def cache_path(cache: Path, mesh: str, sha: str, trial: int, settings: T.Settings) -> Path:
    """The cached marked mesh of (mesh file, trial): a function of the file, the run
    seed (which fixes the key) and the scheme's parameters only."""
    blob = json.dumps({"mesh": sha, "trial": trial, "seed": settings.seed,
                       "params": json_ready(settings.params.to_dict())},
                      sort_keys=True)  # fmt: skip
    return cache / f"{mesh}-t{trial}-{hashlib.sha256(blob.encode()).hexdigest()[:16]}.npz"


def baseline_cache_path(cache: Path, mesh: str, sha: str, trial: int, settings: T.Settings,
                         baseline) -> Path:  # fmt: skip
    """The cached marked mesh of a baseline's (mesh file, trial): a function of the
    file, the run seed and the baseline's parameters only."""
    blob = json.dumps({"mesh": sha, "trial": trial, "seed": settings.seed,
                       "method": baseline.name,
                       "params": json_ready(dataclasses.asdict(baseline.params))},
                      sort_keys=True)  # fmt: skip
    digest = hashlib.sha256(blob.encode()).hexdigest()[:16]
    return cache / f"{mesh}-{baseline.name}-t{trial}-{digest}.npz"


def job_cache_path(cache: Path, job, meshes: dict) -> Path:
    sha = meshes[job.mesh][2]
    if job.method == DEFAULT_METHOD:
        return cache_path(cache, job.mesh, sha, job.trial, job.settings)
    return baseline_cache_path(cache, job.mesh, sha, job.trial, job.settings, job.baseline)


def save_marked(path: Path, vertices: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as fh:
        np.savez(fh, vertices=vertices)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def load_marked(path: Path, n_vertices: int) -> np.ndarray | None:
    if not path.exists():
        return None
    try:
        with np.load(path) as z:
            v = np.array(z["vertices"])
    except (OSError, ValueError, KeyError):
        return None
    return v if v.shape == (n_vertices, 3) else None


def log_error(out: Path, job, exc: BaseException) -> dict:
    entry = {
        "job": job.label,
        "mesh": job.mesh,
        "trial": job.trial,
        "attack": getattr(job, "attack", T.EMBEDDING),
        "error": f"{type(exc).__name__}: {exc}",
        "traceback": "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)),
        "time": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    with open(out / "errors.jsonl", "a", encoding="utf-8") as fh:
        fh.write(json.dumps(entry) + "\n")
        fh.flush()
        os.fsync(fh.fileno())
    return entry
