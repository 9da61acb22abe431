"""Atomic file output: write beside the target, then rename, so no half file is ever seen."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; rename it onto ``path`` on success.

    The block writes the temporary file; when it returns, the file is flushed to disk and
    renamed onto ``path`` (an existing file is replaced only then). When it raises, even
    with ``KeyboardInterrupt``, the temporary file is removed and ``path`` is untouched.

    Args:
        path: the file to produce.

    Yields:
        The temporary file's path (it exists, empty).

    Raises:
        OSError: the folder does not exist or is not writable.
    """
    target = Path(path)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
