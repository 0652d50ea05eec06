"""Where results are written: one object that every table, figure and file goes through.

An :class:`OutputFolder`

* writes each file atomically (a temporary file moved into place), so an interrupted
  command leaves the old file or the new one;
* refuses to write into the project's input folders (``ratings/``, ``questionnaires/``,
  ``demonstrations/``);
* never overwrites a file it did not write: ``.hlstudy-outputs.json`` in the folder
  records the SHA-256 of every file written there, and a file that is not listed, or was
  changed since, is replaced only with ``overwrite=True`` (``--overwrite``);
* marks every output of a run on a modified dataset (``--allow-modified-data``):
  ``MODIFIED DATASET`` in table captions and a ``dataset`` column, in figures, in JSON.

Before a file is replaced its new checksum is recorded next to the old one, so a command
killed between the two steps leaves a file that is still recognised as its own.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
from collections.abc import Iterable, Iterator
from pathlib import Path, PurePosixPath

import pandas as pd

from hlstudy.atomic import write_bytes_atomic
from hlstudy.containment import ContainmentError, check_output_folder, contained_path, plain_name
from hlstudy.errors import HlstudyError
from hlstudy.escaping import to_spreadsheet
from hlstudy.hashing import sha256_file

MANIFEST = ".hlstudy-outputs.json"
MODIFIED_MARK = "MODIFIED DATASET"


class OutputError(HlstudyError):
    """An output that hlstudy will not write (a protected folder, someone else's file)."""


def _sha256_bytes(data: bytes) -> str:
    import hashlib

    return hashlib.sha256(data).hexdigest()


def _inside(path: Path, folder: Path) -> bool:
    try:
        path.relative_to(folder)
    except ValueError:
        return False
    return True


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """An exclusive ``flock`` on the folder itself (no lock file among the outputs; a no-op
    where there is no ``fcntl``)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    handle = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield
    finally:
        fcntl.flock(handle, fcntl.LOCK_UN)
        os.close(handle)


class OutputFolder:
    """A folder that hlstudy writes results into (see the module docstring).

    >>> import tempfile; folder = OutputFolder(tempfile.mkdtemp())
    >>> folder.write_text("note.txt", "hello").name
    'note.txt'
    >>> folder.owns("note.txt")
    True
    """

    def __init__(self, path: str | Path, *, overwrite: bool = False, modified_dataset: bool = False,
                 protected: Iterable[str | Path] = (), adopt: dict[str, str] | None = None) -> None:
        self.root = Path(path)
        self.prefix = ""
        self.overwrite = overwrite
        self.modified_dataset = modified_dataset
        resolved = self.root.resolve()
        for folder in protected:
            folder = Path(folder).resolve()
            if _inside(resolved, folder) or resolved == folder:
                raise OutputError(f"{self.root} is inside {folder}, which holds the project's inputs; write the "
                                  "results somewhere else (e.g. --out results/)")
        if self.root.exists() and not self.root.is_dir():
            raise OutputError(f"{self.root} is a file, not a folder")
        self._manifest: dict[str, dict] = self._read_manifest()
        for name, digest in (adopt or {}).items():  # files an older hlstudy wrote before the manifest existed
            self._manifest.setdefault(name, {"sha256": digest})

    @classmethod
    def of(cls, out: str | Path | OutputFolder) -> OutputFolder:
        """``out`` itself if it is an :class:`OutputFolder`, else a default one at that path."""
        return out if isinstance(out, OutputFolder) else cls(out)

    @property
    def path(self) -> Path:
        """The folder written into (a subfolder of :attr:`root` for :meth:`subfolder` views)."""
        return self.root / self.prefix if self.prefix else self.root

    def subfolder(self, name: str) -> OutputFolder:
        """A view that writes into ``name/`` with the same manifest, flags and checks.

        >>> import tempfile; folder = OutputFolder(tempfile.mkdtemp())
        >>> folder.subfolder("learned").write_text("a.csv", "x").parent.name
        'learned'
        """
        view = object.__new__(OutputFolder)
        view.__dict__.update(self.__dict__)
        view.prefix = f"{self.prefix}{name.strip('/')}/"
        return view

    # ------------------------------------------------------------ ownership
    def _read_manifest(self) -> dict[str, dict]:
        try:
            data = json.loads((self.root / MANIFEST).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            return {}
        files = data.get("files", {}) if isinstance(data, dict) else {}
        if not isinstance(files, dict):
            return {}
        # Only plain names inside the folder: an entry like "../../victim.txt" is never acted on.
        return {str(k): v for k, v in files.items() if isinstance(v, dict) and plain_name(k) is not None}

    def _save_manifest(self, changed: str) -> None:
        """Write this process's entry for ``changed`` into the manifest: read, modified and
        written under an exclusive lock on the folder, so that two commands writing one folder
        at once keep each other's entries."""
        self.root.mkdir(parents=True, exist_ok=True)
        with _locked(self.root):
            current = self._read_manifest()
            if changed in self._manifest:
                current[changed] = self._manifest[changed]
            else:
                current.pop(changed, None)
            self._manifest.clear()  # in place: the subfolder views share this dict
            self._manifest.update(current)
            payload = {"written_by": "hlstudy", "files": dict(sorted(current.items()))}
            write_bytes_atomic(self.root / MANIFEST, (json.dumps(payload, indent=1) + "\n").encode(), sync=False)

    def _target(self, name: str) -> Path:
        """The path of ``name`` in this folder: a :class:`ContainmentError` if the name leaves
        the folder or a link lies on the way."""
        contained_path(self.root, self.prefix + name)
        return self.path / name

    def owns(self, name: str) -> bool:
        """True if ``name`` is absent, or is a file this folder's hlstudy wrote and nobody changed."""
        target = self._target(name)
        if not target.exists():
            return True
        entry = self._manifest.get(self.prefix + name)
        if entry is None or not target.is_file():
            return False
        current = sha256_file(target)
        return current in (entry.get("sha256"), entry.get("previous"))

    def _claim(self, name: str, data: bytes) -> tuple[Path, bool]:
        """Record the new checksum before writing (beside the old one while the write is
        under way); True if the old one must be dropped once the write is done."""
        target = self._target(name)
        if not self.overwrite and not self.owns(name):
            raise OutputError(f"{target} exists and was not written by hlstudy (or was changed since); pass "
                              "--overwrite to replace it, or choose another --out")
        new = _sha256_bytes(data)
        previous = sha256_file(target) if target.is_file() else None
        entry = {"sha256": new, "previous": previous if previous not in (None, new) else None}
        target.parent.mkdir(parents=True, exist_ok=True)
        if self._manifest.get(self.prefix + name) != entry:
            self._manifest[self.prefix + name] = entry
            self._save_manifest(self.prefix + name)
        return target, entry["previous"] is not None

    # ------------------------------------------------------------ writing
    def write_bytes(self, name: str, data: bytes) -> Path:
        """Write ``data`` to ``name`` (a path relative to the folder) atomically."""
        target, settle = self._claim(name, data)
        write_bytes_atomic(target, data)
        if settle:  # the old checksum only covered the moment of the write
            self._manifest[self.prefix + name] = {**self._manifest[self.prefix + name], "previous": None}
            self._save_manifest(self.prefix + name)
        return target

    def write_text(self, name: str, text: str) -> Path:
        """:meth:`write_bytes` of UTF-8 text."""
        return self.write_bytes(name, text.encode("utf-8"))

    def write_json(self, name: str, payload: object) -> Path:
        """JSON (indented), with ``"dataset": "MODIFIED DATASET"`` in every object on a modified dataset."""
        return self.write_text(name, json.dumps(self.mark_json(payload), indent=2) + "\n")

    def mark_json(self, payload: object) -> object:
        """``payload`` with the dataset mark added where the dataset was modified."""
        if not self.modified_dataset:
            return payload
        if isinstance(payload, dict):
            return {"dataset": MODIFIED_MARK, **payload}
        if isinstance(payload, list):
            return [self.mark_json(item) for item in payload]
        return payload

    def write_csv(self, name: str, frame: pd.DataFrame, **options) -> Path:
        """A frame as CSV (``\\n`` line ends); a ``dataset`` first column on a modified dataset."""
        if self.modified_dataset:
            frame = frame.copy()
            frame.insert(0, "dataset", MODIFIED_MARK)
        buffer = io.StringIO()
        to_spreadsheet(frame).to_csv(buffer, lineterminator="\n", **options)  # no cell a spreadsheet runs
        return self.write_text(name, buffer.getvalue())

    def remove(self, name: str) -> bool:
        """Delete ``name`` if this folder's hlstudy wrote it and nobody changed it since (never a
        name outside the folder, nor through a link)."""
        try:
            target = self._target(name)
        except ContainmentError:
            return False
        if target.is_symlink() or not target.is_file() or self.prefix + name not in self._manifest:
            return False
        if not self.owns(name):
            return False
        target.unlink()
        del self._manifest[self.prefix + name]
        self._save_manifest(self.prefix + name)
        return True

    def listed_files(self, listing: str) -> set[str]:
        """What an earlier run wrote into this folder as its own listing says (``experiment.json``,
        ``stimuli.json``: a ``files`` list), if hlstudy wrote that listing and nobody changed it."""
        try:
            listed = json.loads((self.path / listing).read_text(encoding="utf-8")).get("files", [])
        except (OSError, UnicodeDecodeError, ValueError, AttributeError):
            return set()
        if not isinstance(listed, list) or not self.owns(listing):
            return set()
        return {name for name in listed if plain_name(name) is not None}

    def replace_set(self, files: dict[str, bytes], listing: str) -> list[str]:
        """Write a set of files whose listing (``files[listing]``, a JSON ``files`` list) names
        them all, and remove what the earlier set listed and this one does not have (files
        hlstudy wrote and nobody changed; a lab's own files stay).  Returns the removed names.

        >>> import tempfile
        >>> folder = OutputFolder(tempfile.mkdtemp())
        >>> listing = lambda names: json.dumps({"files": names}).encode()
        >>> _ = folder.replace_set({"a.gif": b"1", "b.gif": b"2", "set.json": listing(["a.gif", "b.gif"])}, "set.json")
        >>> folder.replace_set({"a.gif": b"1", "set.json": listing(["a.gif"])}, "set.json")
        ['b.gif']
        """
        earlier = self.listed_files(listing)
        for name, data in files.items():
            self.write_bytes(name, data)
        return [name for name in sorted(earlier - set(files)) if self.remove(name)]

    def relative(self, path: str | Path) -> str:
        """``path`` relative to the root folder (as the manifest names it)."""
        return Path(path).resolve().relative_to(self.root.resolve()).as_posix()


def project_output_folder(paths, out: str | Path | None = None, *, overwrite: bool = False,
                          modified_dataset: bool = False, adopt: dict[str, str] | None = None,
                          inputs: Iterable[str | Path] = ()) -> OutputFolder:
    """The output folder of a command: ``out`` (default ``figures/``), checked by
    :func:`~hlstudy.containment.check_output_folder` against the project, its inputs (ratings,
    questionnaires, the dataset) and the command's own ``inputs``."""
    target = Path(out) if out else paths.figures
    check_output_folder(target, project=paths.root,
                        inputs=(paths.ratings, paths.questionnaires, paths.demonstrations, *inputs))
    return OutputFolder(target, overwrite=overwrite, modified_dataset=modified_dataset,
                        protected=(paths.ratings, paths.questionnaires, paths.demonstrations), adopt=adopt)


def merge_moved_entries(old: Path, new: Path, moved: list[tuple[str, str]]) -> None:
    """After a folder swap that moved files saved meanwhile from ``old`` into ``new`` (pairs of
    relative names), the manifests of ``new`` take over those files' entries from ``old``'s
    (where the file still has the bytes the entry records), so hlstudy still knows them as its own.
    """
    files: list[tuple[str, str]] = []
    for source, destination in moved:
        if (new / destination).is_dir() and not (new / destination).is_symlink():  # a folder moved whole
            files += [(f"{source}/{p.relative_to(new / destination).as_posix()}", p.relative_to(new).as_posix())
                      for p in (new / destination).rglob("*") if p.is_file()]
        else:
            files.append((source, destination))
    updates: dict[Path, dict[str, dict]] = {}
    for source, destination in files:
        parts = PurePosixPath(source).parts
        for depth in range(len(parts)):
            folder = PurePosixPath(*parts[:depth]) if depth else PurePosixPath()
            try:
                entries = json.loads((old / folder / MANIFEST).read_text(encoding="utf-8")).get("files", {})
            except (OSError, ValueError, AttributeError):
                continue
            entry = entries.get(PurePosixPath(*parts[depth:]).as_posix()) if isinstance(entries, dict) else None
            target = new / destination
            if isinstance(entry, dict) and target.is_file() and sha256_file(target) == entry.get("sha256"):
                name = PurePosixPath(destination).relative_to(folder).as_posix()
                updates.setdefault(new / folder, {})[name] = {"sha256": entry["sha256"], "previous": None}
    for folder, entries in updates.items():
        folder = OutputFolder(folder)
        for name, entry in entries.items():
            folder._manifest[name] = entry
            folder._save_manifest(name)
