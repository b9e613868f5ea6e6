"""Outputs that appear whole or not at all.

``atomic_dir(target)`` hands out a fresh temporary folder next to ``target`` (same file system) and,
when the block ends normally, puts it in place of ``target`` (on Linux with one renameat2 EXCHANGE,
elsewhere with two renames); when the block raises (an error, Ctrl-C) the temporary folder is removed
and ``target`` is left exactly as it was. So a folder never mixes an earlier run with an interrupted one.
``atomic_file(target)`` does the same for one file (temporary name + os.replace).

Ctrl-C is held back while the folders are swapped, and delivered right after.
"""
from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import shutil
import signal
import tempfile
import threading

from .errors import WbcgenError

TMP_MARK = ".wbcgen-tmp-"
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def temp_prefix(target: str) -> str:
    """Prefix of the temporary folders and files made for ``target`` (in its parent folder)."""
    return f".{os.path.basename(os.path.abspath(target))}{TMP_MARK}"


def _exchange(a: str, b: str) -> bool:
    """Swap two existing paths in one step (Linux renameat2); False when the system cannot."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (38, 22, 95):     # ENOSYS, EINVAL (file system without EXCHANGE), EOPNOTSUPP
        return False
    raise OSError(err, os.strerror(err), b)


@contextlib.contextmanager
def _sigint_deferred():
    main = threading.current_thread() is threading.main_thread()
    if main:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if main:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _default_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o777 & ~mask


@contextlib.contextmanager
def atomic_dir(target: str, keep: tuple[str, ...] = ()):
    """Yield a temporary folder that replaces ``target`` on success.

    ``keep``: entries of the earlier ``target`` carried over into the new one when the new one has no
    entry of that name (e.g. a generated folder's ``build/``, which is not the generator's output)."""
    final = os.path.realpath(target)
    if os.path.exists(final) and not os.path.isdir(final):
        raise WbcgenError(target, "output folder", "exists and is not a folder")
    parent = os.path.dirname(final)
    try:
        os.makedirs(parent, exist_ok=True)
        tmp = tempfile.mkdtemp(prefix=temp_prefix(final), dir=parent)
    except OSError as e:
        raise WbcgenError(target, "output folder", f"cannot create a folder in {parent}: {e.strerror or e}") from None
    try:
        os.chmod(tmp, os.stat(final).st_mode & 0o7777 if os.path.isdir(final) else _default_mode())
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    with _sigint_deferred():
        _commit(tmp, final, keep)


def _commit(tmp: str, final: str, keep: tuple[str, ...]) -> None:
    if not os.path.isdir(final):
        os.rename(tmp, final)
        return
    if _exchange(tmp, final):
        old = tmp
    else:
        old = tempfile.mkdtemp(prefix=temp_prefix(final), dir=os.path.dirname(final))
        os.rmdir(old)
        os.rename(final, old)
        os.rename(tmp, final)
    for name in keep:
        src, dst = os.path.join(old, name), os.path.join(final, name)
        if os.path.lexists(src) and not os.path.lexists(dst):
            os.rename(src, dst)
    shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def atomic_file(target: str):
    """Yield a temporary file name next to ``target``; it replaces ``target`` on success."""
    final = os.path.abspath(target)
    parent = os.path.dirname(final)
    try:
        os.makedirs(parent, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=temp_prefix(final), suffix=os.path.splitext(final)[1], dir=parent)
    except OSError as e:
        raise WbcgenError(target, "output file", f"cannot create a file in {parent}: {e.strerror or e}") from None
    os.close(fd)
    try:
        os.chmod(tmp, 0o666 & _default_mode())
        yield tmp
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    with _sigint_deferred():
        os.replace(tmp, final)
