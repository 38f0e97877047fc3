"""Rename a file or folder onto a name that must not exist, atomically.

``os.rename`` replaces an existing file and an existing *empty* folder; a check before it
leaves a window in which another process can create the target. On Linux,
``renameat2(..., RENAME_NOREPLACE)`` fails with ``EEXIST`` instead, in one system call, so of
two processes committing to the same name exactly one wins. It is called through ctypes (glibc
2.28 or later); where it is missing or the file system refuses the flag (``ENOSYS``,
``EINVAL``), the fallback is a check followed by ``os.rename``: still safe for what swarmpc
renames (a non-empty folder cannot replace a non-empty folder or a file: ``ENOTEMPTY``,
``EEXIST``, ``ENOTDIR``), but an empty folder created in that short window would be replaced.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import os
import sys
from pathlib import Path
from typing import Any

__all__ = ["rename_noreplace"]

_AT_FDCWD = -100
_RENAME_NOREPLACE = 1
_EXISTS = (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR)


def _load_renameat2() -> Any:
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        function = libc.renameat2
    except (OSError, AttributeError):
        return None
    function.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                         ctypes.c_uint]  # fmt: skip
    function.restype = ctypes.c_int
    return function


_renameat2 = _load_renameat2()


def rename_noreplace(source: str | os.PathLike[str], target: str | os.PathLike[str]) -> None:
    """Rename ``source`` to ``target``; ``FileExistsError`` if ``target`` exists.

    Raises
    ------
    FileExistsError
        If anything (a file, a folder, a symbolic link, dangling or not) is at ``target``.
    OSError
        For any other failure of the rename.
    """
    src, dst = os.fsencode(Path(source)), os.fsencode(Path(target))
    if _renameat2 is not None:
        if _renameat2(_AT_FDCWD, src, _AT_FDCWD, dst, _RENAME_NOREPLACE) == 0:
            return
        code = ctypes.get_errno()
        if code == errno.EEXIST:
            raise FileExistsError(code, os.strerror(code), os.fsdecode(dst))
        if code not in (errno.ENOSYS, errno.EINVAL):
            raise OSError(code, os.strerror(code), os.fsdecode(dst))
    exists = FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), os.fsdecode(dst))
    if os.path.lexists(dst):
        raise exists
    try:
        os.rename(src, dst)
    except OSError as error:
        if error.errno in _EXISTS and os.path.lexists(dst):
            raise exists from None
        raise
