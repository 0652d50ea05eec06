"""One rule for every file hlstudy writes, deletes or locks: it lies inside its folder.

A name an output folder records (its manifest, the report's cache, a stimulus or experiment
listing) is a relative path of plain parts: no ``..``, no absolute path, no link on the way.
A folder a command writes into (``--out``) may not be or hold the project, its ``.git``, the
package, a parent of the project or of the home folder, nor overlap a folder of inputs.
Files are opened without following a link, and new ones are created exclusively.

>>> import tempfile
>>> root = Path(tempfile.mkdtemp())
>>> contained_path(root, "tables/a.csv") == root / "tables" / "a.csv"
True
>>> contained_path(root, "../victim.txt")
Traceback (most recent call last):
hlstudy.containment.ContainmentError: '../victim.txt' is not a plain path inside ...: hlstudy only writes ...
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Iterable
from pathlib import Path, PurePosixPath

from hlstudy.errors import HlstudyError

#: The package's own folder (no command writes into it).
PACKAGE = Path(__file__).resolve().parent
NO_FOLLOW = getattr(os, "O_NOFOLLOW", 0)
CLOSE_ON_EXEC = getattr(os, "O_CLOEXEC", 0)


class ContainmentError(HlstudyError):
    """A path outside the folder it belongs to, a link in the way, or an output folder that
    would overwrite the project or its inputs."""


def plain_name(name: object) -> PurePosixPath | None:
    """``name`` as a relative path of plain parts, or None if it is not one (absolute, with
    ``..`` or ``.``, empty parts, a NUL or a backslash, not text).

    >>> plain_name("figures/a.png"), plain_name("../x"), plain_name("/etc/passwd"), plain_name("a//b")
    (PurePosixPath('figures/a.png'), None, None, None)
    """
    if not isinstance(name, str) or not name or "\0" in name or "\\" in name or name.startswith("/"):
        return None
    parts = name.split("/")
    if any(part in ("", ".", "..") for part in parts):
        return None
    return PurePosixPath(name)


def contained_path(root: str | Path, name: str) -> Path:
    """``root / name``, refusing a name that leaves ``root`` and a link (to a file or a
    folder) anywhere below ``root`` on the way (``root`` itself may be a link: the user's own
    choice of where the folder lives)."""
    root = Path(root)
    relative = plain_name(name)
    if relative is None:
        raise ContainmentError(f"{name!r} is not a plain path inside {root}: hlstudy only writes and removes files "
                               "inside their own folder")
    here = root
    for part in relative.parts:
        here = here / part
        try:
            mode = os.lstat(here).st_mode
        except FileNotFoundError:
            break
        if stat.S_ISLNK(mode):
            raise ContainmentError(f"{here} is a symbolic link: hlstudy does not write or delete through links; "
                                   "remove the link (or make it a real folder) and run again")
    return root / relative


def is_inside(path: str | Path, folder: str | Path) -> bool:
    """True if ``path`` is ``folder`` or lies below it, links resolved (neither needs to exist).

    >>> is_inside("/tmp/a/../b", "/tmp"), is_inside("/tmp", "/tmp/b")
    (True, False)
    """
    return Path(os.path.realpath(path)).is_relative_to(os.path.realpath(folder))


def _overlap(a: Path, b: Path) -> bool:
    return a.is_relative_to(b) or b.is_relative_to(a)


def check_output_folder(out: str | Path, *, project: str | Path, inputs: Iterable[str | Path] = (),
                        home: str | Path | None = None) -> Path:
    """The real path of ``out`` if a command may write (and replace files) there, else a
    :class:`ContainmentError` naming the rule: not the project nor a parent of it, not in a
    ``.git`` folder nor a repository's root, not the package nor around it, not a parent of
    the home folder, and no overlap with a folder of ``inputs``.

    >>> import tempfile
    >>> project = Path(tempfile.mkdtemp())
    >>> check_output_folder(project / "figures", project=project) == (project / "figures").resolve()
    True
    >>> check_output_folder(project / "..", project=project)
    Traceback (most recent call last):
    hlstudy.containment.ContainmentError: ... holds the project (...): give --out a folder of its own, ...
    """
    given = Path(out)
    real = Path(os.path.realpath(given))
    root = Path(os.path.realpath(project))
    own = "give --out a folder of its own, e.g. figures/ or results/"
    if root.is_relative_to(real):
        raise ContainmentError(f"{given} holds the project ({root}): {own}")
    if ".git" in real.parts or (real / ".git").exists():
        raise ContainmentError(f"{given} is {'inside' if '.git' in real.parts else 'the root of'} a git "
                               f"repository's own folder: {own}")
    if _overlap(real, PACKAGE):
        raise ContainmentError(f"{given} {'is inside' if real.is_relative_to(PACKAGE) else 'holds'} the hlstudy "
                               f"package ({PACKAGE}): {own}")
    home = Path(os.path.realpath(home if home is not None else Path.home()))
    if home.is_relative_to(real):
        raise ContainmentError(f"{given} holds your home folder ({home}): {own}")
    for folder in inputs:
        for form in {Path(os.path.abspath(folder)), Path(os.path.realpath(folder))}:
            if _overlap(real, form):
                raise ContainmentError(f"{given} {'is inside' if real.is_relative_to(form) else 'holds'} {form}, "
                                       f"which holds inputs: {own}")
    return real


def open_no_follow(path: str | Path, flags: int, mode: int = 0o644) -> int:
    """``os.open`` that refuses a link at ``path`` (and closes the descriptor in programs a
    child process runs): the descriptor, or a :class:`ContainmentError` naming the link.

    >>> import tempfile
    >>> fd = open_no_follow(Path(tempfile.mkdtemp()) / "x", os.O_WRONLY | os.O_CREAT); os.close(fd)
    """
    try:
        return os.open(path, flags | NO_FOLLOW | CLOSE_ON_EXEC, mode)
    except OSError as exc:
        if exc.errno == errno.ELOOP or (exc.errno == errno.EEXIST and os.path.islink(path)):
            raise ContainmentError(f"{path} is a symbolic link: hlstudy does not write through links; remove it and "
                                   "run again") from None
        raise
