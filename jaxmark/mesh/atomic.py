"""Atomic file writes: a complete file appears at its path, or nothing does.

The data goes to a temporary file in the target's directory, is flushed and fsynced,
and is then renamed (or hard-linked, which refuses to replace a file that appeared
meanwhile) onto the target; the directory is fsynced after. A failure at any step
removes the temporary file and leaves the target as it was.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write"]


def atomic_write(target: Path, data: bytes, overwrite: bool) -> None:
    """Write ``data`` to ``target`` via a fsynced temporary file in the same directory.

    With ``overwrite`` False the final step is a hard link, which fails if ``target`` appeared
    meanwhile (no race); where links are not supported it falls back to check-then-rename.
    """
    directory = target.parent
    fd, temp_name = tempfile.mkstemp(dir=directory, prefix=f".{target.name}.", suffix=".tmp")
    temp = Path(temp_name)
    try:
        with os.fdopen(fd, "wb") as handle:
            umask = os.umask(0)
            os.umask(umask)
            os.fchmod(handle.fileno(), 0o666 & ~umask)  # mkstemp makes it 0600
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        if overwrite:
            os.replace(temp, target)
        else:
            try:
                os.link(temp, target)
            except FileExistsError:
                raise FileExistsError(
                    f"{target}: file exists (pass overwrite=True to replace it)"
                ) from None
            except OSError:  # no hard links on this file system
                if target.exists():
                    raise FileExistsError(
                        f"{target}: file exists (pass overwrite=True to replace it)"
                    ) from None
                os.replace(temp, target)
            else:
                temp.unlink()
        _fsync_directory(directory)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise


def _fsync_directory(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
