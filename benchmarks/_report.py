"""How the benchmarks write a report: ``STEM.json`` (NaN as null) and ``STEM.md`` side by side."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path


def write_report(out: Path, stem: str, report: dict, markdown: Callable[[dict], str]) -> list[Path]:
    """Write ``report`` to ``out/STEM.json`` and ``markdown(report)`` to ``out/STEM.md``."""
    from jaxmark.evaluate.store import json_ready  # NaN -> None

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{stem}.json", out / f"{stem}.md"]
    paths[0].write_text(json.dumps(json_ready(report), indent=1) + "\n")
    paths[1].write_text(markdown(report))
    return paths
