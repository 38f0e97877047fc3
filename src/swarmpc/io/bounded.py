"""Open only regular files, read at most a bounded number of bytes.

A run folder, a sweep folder or a sweep file may hold anything: a FIFO (``open`` would block
for ever), a link to ``/dev/zero`` (a read would fill the memory), a folder where a file
should be, a file of gigabytes. :func:`read_bounded` opens without blocking, refuses anything
that is not a regular file before reading a byte and never reads more than its bound; every
refusal is a :class:`~swarmpc.errors.SwarmpcError` naming the file.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from swarmpc.errors import SwarmpcError

__all__ = ["MAX_CSV_BYTES", "MAX_TEXT_BYTES", "read_bounded", "read_bounded_text"]

MAX_TEXT_BYTES = 64 * 2**20
"""Bound of a JSON or TOML file read back (a summary of 1000 UAVs is a few MB)."""

MAX_CSV_BYTES = 2 * 2**30
"""Bound of a CSV file read back (10^6 steps of 10 UAVs is about 1.5 GB)."""


def _fail(path: Path, what: str) -> SwarmpcError:
    return SwarmpcError(f"{path.name}: {what} (in {path.parent})")


def read_bounded(path: str | os.PathLike[str], limit: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of the regular file ``path`` (links followed), at most ``limit`` of them.

    Raises
    ------
    SwarmpcError
        If ``path`` is missing, unreadable, not a regular file (a folder, a FIFO, a device) or
        larger than ``limit`` bytes.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise _fail(path, "file is missing") from None
    except IsADirectoryError:
        raise _fail(path, "is a folder, expected a file") from None
    except OSError as error:
        raise _fail(path, f"cannot be opened ({error.strerror or error})") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise _fail(path, "is a folder, expected a file")
        if not stat.S_ISREG(info.st_mode):
            raise _fail(path, "is not a regular file (a FIFO, a device or a socket); refused")
        if info.st_size > limit:
            raise _fail(path, f"is {info.st_size:,} bytes, larger than the {limit:,} allowed")
        os.set_blocking(fd, True)
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as error:
        raise _fail(path, f"cannot be read ({error.strerror or error})") from None
    finally:
        os.close(fd)
    if size > limit:
        raise _fail(path, f"grew beyond the {limit:,} bytes allowed while it was read")
    return b"".join(chunks)


def read_bounded_text(path: str | os.PathLike[str], limit: int = MAX_TEXT_BYTES) -> str:
    """:func:`read_bounded`, decoded as UTF-8 (a leading byte-order mark dropped).

    Raises
    ------
    SwarmpcError
        As :func:`read_bounded`, and for bytes that are not UTF-8 (a binary file).
    """
    path = Path(path)
    raw = read_bounded(path, limit)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        line = raw[: error.start].count(b"\n") + 1
        raise _fail(path, f"line {line}: not UTF-8 text (a binary file?)") from None
