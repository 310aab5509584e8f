"""The docstring examples of the package run as doctests.

Every module under jaxmark/ whose source holds a ``>>>`` example is collected (so examples
added later are picked up without editing this file), imported, and its examples are run
with ``doctest`` (ELLIPSIS and NORMALIZE_WHITESPACE on). A module whose import needs an
optional dependency that is not installed is skipped with the reason.
"""

from __future__ import annotations

import doctest
import importlib
import io
from pathlib import Path

import pytest

PACKAGE_DIR = Path(__file__).resolve().parents[1] / "jaxmark"


def _modules_with_examples() -> list[str]:
    names = []
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        if ">>>" not in path.read_text(encoding="utf-8"):
            continue
        parts = path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names.append(".".join(parts))
    return names


MODULES = _modules_with_examples()


def test_the_public_api_has_examples():
    assert "jaxmark.scheme.watermark" in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name and not exc.name.startswith("jaxmark"):
            pytest.skip(f"{name} needs {exc.name}, which is not installed")
        raise
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    tests = doctest.DocTestFinder(exclude_empty=True).find(module, name)
    assert tests, f"{name} mentions '>>>' but doctest finds no example in it"
    runner = doctest.DocTestRunner(optionflags=flags)
    out = io.StringIO()
    for test in tests:
        runner.run(test, out=out.write)
    result = runner.summarize(verbose=False)
    report = out.getvalue()
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed:\n{report}"
