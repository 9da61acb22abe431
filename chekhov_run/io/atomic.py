"""Atomic file output: write beside the target, then rename, so no half file is ever seen."""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path


def _umask() -> int:
    """Return the process's umask without changing it (Linux reports it in /proc)."""
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    # Elsewhere: set and restore it; meanwhile (microseconds) files are made more private.
    mask = os.umask(0o077)
    os.umask(mask)
    return mask


def output_mode(path: Path) -> int:
    """Return the permission bits ``path`` gets when written through :func:`atomic_output`.

    A new file gets what ``open()`` would give it, 0o666 less the umask (0o644 under umask
    022); a file being replaced keeps its own permission bits, as editors and ``cp`` do.
    """
    try:
        return stat.S_IMODE(path.stat().st_mode) & 0o777
    except FileNotFoundError:
        return 0o666 & ~_umask()


@contextlib.contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; rename it onto ``path`` on success.

    The block writes the temporary file; when it returns, the file is flushed to disk and
    renamed onto ``path`` (an existing file is replaced only then). When it raises, even
    with ``KeyboardInterrupt``, the temporary file is removed and ``path`` is untouched.
    The file's mode is :func:`output_mode`'s (not ``mkstemp``'s private 0o600).

    Args:
        path: the file to produce.

    Yields:
        The temporary file's path (it exists, empty).

    Raises:
        OSError: the folder does not exist or is not writable.
    """
    target = Path(path)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    tmp = Path(name)
    try:
        try:
            os.fchmod(fd, output_mode(target))
        finally:
            os.close(fd)
        yield tmp
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
