"""The public surfaces of jaxmark.scheme and jaxmark.mesh, and no private reach-ins
across packages."""

import ast
import importlib
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SUBPACKAGES = ("attacks", "baselines", "evaluate", "mesh", "scheme", "spheroidal", "tune")


@pytest.mark.parametrize("name", ["jaxmark.scheme", "jaxmark.mesh"])
def test_public_names_resolve_to_their_modules(name):
    pkg = importlib.import_module(name)
    assert pkg.__all__ == sorted(pkg.__all__) and len(set(pkg.__all__)) == len(pkg.__all__)
    for public in pkg.__all__:
        value = getattr(pkg, public)
        home = importlib.import_module(pkg._LAZY[public])
        assert getattr(home, public) is value
    with pytest.raises(AttributeError):
        pkg.no_such_name  # noqa: B018


def _package(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) >= 2 and parts[1] in SUBPACKAGES else parts[0]


def _own_package(path: pathlib.Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("").parts
    return _package(".".join(rel)) if rel[0] == "jaxmark" else rel[0]


def test_no_private_names_imported_across_packages():
    found = []
    files = list((ROOT / "jaxmark").rglob("*.py")) + list((ROOT / "benchmarks").glob("*.py"))
    for path in files:
        own = _own_package(path)
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("jaxmark"):
                if _package(node.module) == own:
                    continue
                for alias in node.names:
                    if alias.name.startswith("_") and not alias.name.startswith("__"):
                        rel = path.relative_to(ROOT)
                        found.append(f"{rel}:{node.lineno}: {node.module}.{alias.name}")
    assert not found, found
