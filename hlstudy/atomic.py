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
import stat
import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from hlstudy.containment import open_no_follow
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
    created = False
    try:
        # Created exclusively and never through a link: what is at the temporary name is not ours.
        fd = open_no_follow(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL)
        created = True
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            if sync:
                handle.flush()
                os.fsync(handle.fileno())
        os.replace(temporary, path)  # replaces a link at ``path`` itself, never what it points to
        created = False
    except OSError as exc:
        if exc.filename is None or exc.filename == str(temporary):
            # A write error (the disk full) names the temporary file or none: name the file meant.
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
    finally:
        if created:
            temporary.unlink(missing_ok=True)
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


def commit_folder(staged: Path, target: Path, snapshot: Snapshot | None = None,
                  merge: Callable[[Path, Path, list[tuple[str, str]]], None] | None = None
                  ) -> list[tuple[str, str]]:
    """Put the complete folder ``staged`` in place of ``target`` (which may exist).

    The old folder, if any, ends up under a hidden trash name and is deleted.  With the
    ``snapshot`` :func:`staged_copy` took, what was saved into ``target`` while the new state
    was built (files, links and folders that are new or changed since) is moved into the new
    folder first: under its own name where that is free, else beside it as ``NAME (yours).EXT``.
    ``merge(old, new, moved)`` then runs before the old folder goes (the output manifests
    take over the moved files' entries).  Returns the moved names (old, new), relative.
    """
    for path in staged.rglob("*"):
        if path.is_file() and not path.is_symlink():
            with open(path, "rb") as handle:
                os.fsync(handle.fileno())
    fsync_directory(staged)
    if not target.exists() and not target.is_symlink():
        os.rename(staged, target)
        fsync_directory(target.parent)
        return []
    if exchange_paths(staged, target):
        old = staged  # after the swap the staging name holds the old folder
    else:
        old = target.with_name(f"{TRASH_PREFIX}{target.name}-{os.getpid()}-{secrets.token_hex(4)}")
        os.rename(target, old)
        os.rename(staged, target)
    moved: list[tuple[str, str]] = []
    try:
        if snapshot is not None:
            moved = _carry_over(old, target, snapshot)
            if merge is not None and moved:
                merge(old, target, moved)
    finally:
        fsync_directory(target.parent)
        shutil.rmtree(old, ignore_errors=True)
    return moved


def _free_name(path: Path) -> Path:
    stem, suffix = (path.name.split(".", 1) + [""])[:2] if not path.name.startswith(".") else (path.name, "")
    suffix = f".{suffix}" if suffix else ""
    for k in range(1, 10_000):
        label = "yours" if k == 1 else f"yours {k}"
        candidate = path.with_name(f"{stem} ({label}){suffix}")
        if not os.path.lexists(candidate):
            return candidate
    raise OSError(17, "no free name to keep a file saved during the run", str(path))


def _carry_over(old: Path, new: Path, snapshot: Snapshot) -> list[tuple[str, str]]:
    """Move into ``new`` what ``old`` holds that the snapshot does not know (see :func:`commit_folder`)."""
    moved: list[tuple[str, str]] = []
    for folder, dirnames, filenames in os.walk(old):
        here = Path(folder)
        rel_dir = here.relative_to(old)
        links = [d for d in dirnames if (here / d).is_symlink()]
        dirnames[:] = [d for d in dirnames if d not in links and not d.startswith((STAGING_PREFIX, TRASH_PREFIX))]
        for d in list(dirnames):
            rel = (rel_dir / d).as_posix()
            if rel not in snapshot.folders and not os.path.lexists(new / rel):
                os.rename(here / d, new / rel)  # a whole folder saved meanwhile
                moved.append((rel, rel))
                dirnames.remove(d)
        for name in filenames + links:
            rel = (rel_dir / name).as_posix()
            source = here / name
            info = os.lstat(source)
            if snapshot.files.get(rel) == (info.st_ino, info.st_size, info.st_mtime_ns):
                continue  # as it was when staged: the new run decided about it
            destination = new / rel
            if os.path.lexists(destination):
                if os.path.samestat(info, os.lstat(destination)):
                    continue  # edited in place: the new folder links the same file
                if name in snapshot.merged:
                    continue  # merged by the caller, never kept as a second copy
                destination = _free_name(destination)
            destination.parent.mkdir(parents=True, exist_ok=True)
            os.rename(source, destination)
            moved.append((rel, destination.relative_to(new).as_posix()))
    for rel, (inode, _, _) in snapshot.files.items():
        # Deleted meanwhile, and the new run kept it as it was: deleted in the new folder too.
        if not os.path.lexists(old / rel) and os.path.lexists(new / rel) and os.lstat(new / rel).st_ino == inode:
            os.unlink(new / rel)
    return moved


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


#: Lock descriptors this process holds: a forked child closes its copies at once, so a lock
#: is released when its holder dies even if the holder's workers live on.
_HELD_LOCKS: set[int] = set()


def _close_held_locks_in_child() -> None:
    for fd in list(_HELD_LOCKS):
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD_LOCKS.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_close_held_locks_in_child)


def _lock_descriptor(lock_file: Path) -> int:
    """The lock file opened for reading and writing, never through a link (a link there would
    have the lock's record written into whatever it points at)."""
    return open_no_follow(lock_file, os.O_RDWR | os.O_CREAT, 0o644)


@contextlib.contextmanager
def folder_lock(parent: str | Path) -> Iterator[None]:
    """Hold an exclusive lock on ``parent`` (one writer at a time; readers need none).

    Uses ``fcntl.flock`` where available; elsewhere it is a no-op.

    >>> import tempfile
    >>> with folder_lock(tempfile.mkdtemp()):
    ...     pass
    """
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    fd = _lock_descriptor(parent / LOCK_NAME)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        _HELD_LOCKS.add(fd)
        try:
            yield
        finally:
            _HELD_LOCKS.discard(fd)
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


class BusyError(HlstudyError):
    """Another hlstudy process holds the lock (its pid and start in the message)."""


@contextlib.contextmanager
def exclusive_run(lock_file: str | Path, what: str, say=None) -> Iterator[None]:
    """Hold ``lock_file`` for a whole run, or raise :class:`BusyError` at once if another
    process holds it (a second ``hlstudy report`` on the same folder refuses, never
    interleaves).  The file records the holder's pid and start time for that message and is
    emptied when the run ends; the lock itself is the ``flock``, released by the kernel when
    the holder dies (its forked workers close their copies).  A record left by a holder that
    was killed is taken over, with one line through ``say`` saying so.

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
    fd = _lock_descriptor(lock_file)
    try:
        def record() -> str:
            return os.pread(fd, 4096, 0).decode("utf-8", "replace").strip()

        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = record() or "another process"
            raise BusyError(f"{what} is being written by {holder}; wait for it to finish, or write elsewhere "
                            "with --out DIR") from None
        _HELD_LOCKS.add(fd)
        try:
            left = record()
            if left and say is not None:
                say(f"note: the run before ({left.removeprefix('hlstudy ')}) ended without finishing (killed?); "
                    "its lock is taken over")
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"hlstudy (pid {os.getpid()}, started {time.strftime('%Y-%m-%d %H:%M:%S')})\n".encode(), 0)
            try:
                yield
            finally:
                os.ftruncate(fd, 0)  # an empty record: this run ended as it should
        finally:
            _HELD_LOCKS.discard(fd)
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


@dataclass(frozen=True)
class Snapshot:
    """What a folder held when :func:`staged_copy` staged it: each file's (inode, size,
    modification time in ns) and each folder, by relative path; ``merged`` names the files
    (an output manifest) that :func:`commit_folder`'s caller merges instead of keeping twice."""

    files: dict[str, tuple[int, int, int]]
    folders: frozenset[str]
    merged: frozenset[str] = frozenset()


def staged_copy(target: str | Path, merged: Iterable[str] = ()) -> tuple[Path, Snapshot]:
    """A hidden staging folder beside ``target`` holding its files (empty when ``target`` does
    not exist), to build the next state in before :func:`commit_folder`, and the snapshot of
    what ``target`` held.

    Files are hard links (a large folder is not copied byte by byte; copied where the file
    system has no links): every hlstudy writer replaces a file with a new one, never
    rewrites it in place, so the old folder keeps its bytes.  Links are copied as links and
    never followed.

    >>> import tempfile; folder = Path(tempfile.mkdtemp()) / "out"; _ = write_text_atomic(folder / "a.txt", "x")
    >>> staged, snapshot = staged_copy(folder)
    >>> (staged / "a.txt").read_text(), sorted(snapshot.files)
    ('x', ['a.txt'])
    """
    target = Path(target)
    staged = staging_folder(target.parent, target.name)
    files: dict[str, tuple[int, int, int]] = {}
    folders: set[str] = set()
    if target.is_dir():
        for folder, dirnames, filenames in os.walk(target):
            here = Path(folder)
            rel_dir = here.relative_to(target)
            links = [d for d in dirnames if (here / d).is_symlink()]
            dirnames[:] = [d for d in dirnames
                           if d not in links and not d.startswith((STAGING_PREFIX, TRASH_PREFIX))]
            for d in dirnames:
                folders.add((rel_dir / d).as_posix())
                (staged / rel_dir / d).mkdir()
            for name in filenames + links:
                source, copy = here / name, staged / rel_dir / name
                info = os.lstat(source)
                if stat.S_ISLNK(info.st_mode):
                    os.symlink(os.readlink(source), copy)
                elif stat.S_ISREG(info.st_mode):
                    try:
                        os.link(source, copy, follow_symlinks=False)
                    except OSError:
                        shutil.copy2(source, copy, follow_symlinks=False)
                else:
                    continue  # a pipe or a device is not ours to copy: carried over as it is
                files[(rel_dir / name).as_posix()] = (info.st_ino, info.st_size, info.st_mtime_ns)
    return staged, Snapshot(files, frozenset(folders), frozenset(merged))
