"""A progress bar: tqdm when it is installed, else a plain line on stderr."""

from __future__ import annotations

import sys


class _Plain:
    def __init__(self, total, desc):
        self.total, self.desc, self.n = total, desc, 0
        self.post = ""

    def update(self, k=1):
        self.n += k
        end = "\n" if self.n >= self.total else ""
        print(f"\r{self.desc}: {self.n}/{self.total} {self.post}", end=end, file=sys.stderr)

    def set_postfix_str(self, s):
        self.post = s

    def close(self):
        pass


class _Silent(_Plain):
    def update(self, k=1):
        self.n += k


def progress(total: int, desc: str, enabled: bool = True):
    """A bar with ``update``, ``set_postfix_str`` and ``close``."""
    if not enabled:
        return _Silent(total, desc)
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is optional
        return _Plain(total, desc)
    return tqdm(total=total, desc=desc, leave=False)
