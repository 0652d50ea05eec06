"""Writing files and folders so that a killed command leaves the old state or the new one.

A file is written next to its target under a hidden temporary name, flushed to disk and
moved over the target with one ``os.replace`` (atomic on POSIX and Windows).  A folder is
built under a hidden staging name and swapped with the old one in one system call where the
operating system has one (Linux ``renameat2(RENAME_EXCHANGE)``, macOS ``renamex_np(RENAME_SWAP)``);
elsewhere the old folder is moved aside first, which leaves a short window in which the
folder is absent, never half-written.

Readers in this package never look at names that start with a dot, so staged and
discarded folders (``.hlstudy-staging-*``, ``.hlstudy-trash-*``) are invisible to them.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import secrets
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

from hlstudy.errors import HlstudyError

STAGING_PREFIX = ".hlstudy-staging-"
TRASH_PREFIX = ".hlstudy-trash-"
LOCK_NAME = ".hlstudy.lock"


def fsync_directory(folder: Path) -> None:
    if os.name != "posix":
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_bytes_atomic(path: str | Path, data: bytes, sync: bool = True) -> Path:
    """Write ``data`` to ``path`` so that readers see the old bytes or the new, never a part.

    ``sync`` also flushes the bytes to disk before the rename (against power loss, not
    needed against a killed process).

    >>> import tempfile; p = Path(tempfile.mkdtemp()) / "x.txt"
    >>> write_bytes_atomic(p, b"hello").read_bytes()
    b'hello'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with open(temporary, "wb") as handle:
            handle.write(data)
            if sync:
                handle.flush()
                os.fsync(handle.fileno())
        os.replace(temporary, path)
    except OSError as exc:
        if exc.filename is None or exc.filename == str(temporary):
            # A write error (the disk full) names the temporary file or none: name the file meant.
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
    finally:
        if temporary.exists():
            temporary.unlink()
    if sync:
        fsync_directory(path.parent)
    return path


def write_text_atomic(path: str | Path, text: str) -> Path:
    """:func:`write_bytes_atomic` of UTF-8 text (newlines written as given)."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def _libc():
    name = ctypes.util.find_library("c")
    return ctypes.CDLL(name, use_errno=True) if name else None


def exchange_paths(a: str | Path, b: str | Path) -> bool:
    """Swap two existing paths in one system call; False where the system cannot.

    Linux: ``renameat2(AT_FDCWD, a, AT_FDCWD, b, RENAME_EXCHANGE)``; macOS:
    ``renamex_np(a, b, RENAME_SWAP)``.  Raises ``OSError`` if the call exists but fails.
    """
    libc = _libc()
    if libc is None:
        return False
    src, dst = os.fsencode(str(a)), os.fsencode(str(b))
    if sys.platform.startswith("linux") and hasattr(libc, "renameat2"):
        at_fdcwd, rename_exchange = -100, 2
        result = libc.renameat2(at_fdcwd, src, at_fdcwd, dst, rename_exchange)
    elif sys.platform == "darwin" and hasattr(libc, "renamex_np"):
        rename_swap = 2
        result = libc.renamex_np(src, dst, rename_swap)
    else:
        return False
    if result != 0:
        errno = ctypes.get_errno()
        if errno in (38, 22, 95):  # ENOSYS, EINVAL, EOPNOTSUPP: the file system cannot
            return False
        raise OSError(errno, os.strerror(errno), str(a))
    return True


def staging_folder(parent: str | Path, name: str) -> Path:
    """A new, empty, hidden folder in ``parent`` in which to build ``name``."""
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    folder = parent / f"{STAGING_PREFIX}{name}-{os.getpid()}-{secrets.token_hex(4)}"
    folder.mkdir()
    return folder


def commit_folder(staged: Path, target: Path) -> None:
    """Put the complete folder ``staged`` in place of ``target`` (which may exist).

    The old folder, if any, ends up under a hidden trash name and is deleted.
    """
    for path in staged.rglob("*"):
        if path.is_file():
            with open(path, "rb") as handle:
                os.fsync(handle.fileno())
    fsync_directory(staged)
    if not target.exists() and not target.is_symlink():
        os.rename(staged, target)
        fsync_directory(target.parent)
        return
    if exchange_paths(staged, target):
        old = staged  # after the swap the staging name holds the old folder
    else:
        old = target.with_name(f"{TRASH_PREFIX}{target.name}-{os.getpid()}-{secrets.token_hex(4)}")
        os.rename(target, old)
        os.rename(staged, target)
    fsync_directory(target.parent)
    shutil.rmtree(old, ignore_errors=True)


def remove_leftovers(parent: str | Path, older_than_pid_check: bool = True) -> list[Path]:
    """Delete staging and trash folders that killed commands left in ``parent``.

    A folder whose owner process still runs is kept (its command is not finished).
    """
    parent = Path(parent)
    removed: list[Path] = []
    if not parent.is_dir():
        return removed
    for path in parent.iterdir():
        if not path.name.startswith((STAGING_PREFIX, TRASH_PREFIX)):
            continue
        pid = _owner_pid(path.name)
        if older_than_pid_check and pid is not None and pid != os.getpid() and _alive(pid):
            continue
        shutil.rmtree(path, ignore_errors=True)
        removed.append(path)
    return removed


def _owner_pid(name: str) -> int | None:
    parts = name.rsplit("-", 2)
    try:
        return int(parts[-2])
    except (IndexError, ValueError):
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextlib.contextmanager
def folder_lock(parent: str | Path) -> Iterator[None]:
    """Hold an exclusive lock on ``parent`` (one writer at a time; readers need none).

    Uses ``fcntl.flock`` where available; elsewhere it is a no-op.
    """
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    with open(parent / LOCK_NAME, "a+b") as handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


class BusyError(HlstudyError):
    """Another hlstudy process holds the lock (its pid and start in the message)."""


@contextlib.contextmanager
def exclusive_run(lock_file: str | Path, what: str) -> Iterator[None]:
    """Hold ``lock_file`` for a whole run, or raise :class:`BusyError` at once if another
    process holds it (a second ``hlstudy report`` on the same folder refuses, never
    interleaves).  The file records the holder's pid and start time for that message; the
    lock itself is the ``flock``, released by the kernel when the holder dies.

    >>> import tempfile; lock = Path(tempfile.mkdtemp()) / ".lock"
    >>> with exclusive_run(lock, "the report folder"):
    ...     pass
    """
    import time

    lock_file = Path(lock_file)
    lock_file.parent.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    handle = open(lock_file, "a+")  # noqa: SIM115 - held open for the whole run
    try:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise BusyError(f"{what} is being written by {holder}; wait for it to finish, or write elsewhere "
                            "with --out DIR") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"hlstudy (pid {os.getpid()}, started {time.strftime('%Y-%m-%d %H:%M:%S')})\n")
        handle.flush()
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
    finally:
        handle.close()


def staged_copy(target: str | Path) -> Path:
    """A hidden staging folder beside ``target`` holding a copy of its files (empty when
    ``target`` does not exist), to build the next state in before :func:`commit_folder`.

    Real copies, not hard links: a writer that rewrote a file in place would otherwise change
    the old folder too.
    """
    target = Path(target)
    staged = staging_folder(target.parent, target.name)
    if target.is_dir():
        shutil.copytree(target, staged, symlinks=True, dirs_exist_ok=True)
    return staged
