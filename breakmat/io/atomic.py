"""Writing a file so that a reader never sees it half written: a temporary file beside it,
moved over it with :func:`os.replace` once complete (the one atomic writer of breakmat and fem).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_path", "atomic_write_text"]


@contextlib.contextmanager
def atomic_path(path, durable: bool = True):
    """Yield a temporary path next to ``path``; on success move it over ``path`` (atomic).

    Write the file to the yielded path. When the block raises, the temporary file is removed and
    ``path`` keeps its old content. ``durable`` syncs the file to disk before the move.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield Path(tmp)
        if durable:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str, durable: bool = True) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path, durable) as tmp:
        tmp.write_text(text)
    return Path(path)
