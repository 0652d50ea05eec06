"""Get the public demonstration dataset onto this machine, verified against its manifest.

Source: the authors' public repository (Hossain et al.), pinned at one commit; only its two
CSV folders are used.  Every file is checked against ``MANIFEST.sha256`` (SHA-256), which is
committed with the package; the data files themselves are never committed.  A fetch writes
into a temporary folder beside the destination and moves the verified folders into place
only at the end, so a failed fetch leaves nothing half-written.
"""

from __future__ import annotations

import os
import shutil
import tarfile
import tempfile
import urllib.error
import urllib.request
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from hlstudy.errors import DatasetError
from hlstudy.hashing import sha256_file
from hlstudy.results import Result

SOURCE_REPOSITORY = "kenanalperen/Trajectory-and-Force-Data-for-Handwritten-Alphabet-Generation"
SOURCE_COMMIT = "4a5506f99fee157ec57cebebd4e38e16cd8b6329"
SOURCE_URL = f"https://codeload.github.com/{SOURCE_REPOSITORY}/tar.gz/{SOURCE_COMMIT}"
# upstream folder -> our folder
SOURCE_FOLDERS = {
    "Experiment_Character_Data_csv": "human",
    "RL_Generated_Character_Data_csv": "generated",
}
DATASET_FOLDERS = tuple(SOURCE_FOLDERS.values())


def read_manifest(path: str | Path | None = None) -> dict[str, str]:
    """The manifest as ``{relative path: sha256}`` (``human/A_Uppercase.csv`` -> hex digest).

    >>> len(read_manifest())
    104
    """
    if path is None:
        text = resources.files("hlstudy.data").joinpath("MANIFEST.sha256").read_text()
    else:
        text = Path(path).read_text()
    manifest: dict[str, str] = {}
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        parts = line.split()
        if len(parts) != 2 or len(parts[0]) != 64:
            raise DatasetError(f"manifest line {number} is not '<sha256>  <path>': {line!r}")
        manifest[parts[1]] = parts[0]
    return manifest


def sha256_of(path: Path) -> str:
    """Hex SHA-256 of a file's bytes (:func:`hlstudy.hashing.sha256_file`).

    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "x"; _ = p.write_bytes(b"")
    >>> sha256_of(p)[:8]
    'e3b0c442'
    """
    return sha256_file(path)


@dataclass(frozen=True, repr=False)
class VerifyResult(Result):
    """Outcome of checking a dataset folder against the manifest."""

    missing: tuple[str, ...]
    extra: tuple[str, ...]
    altered: tuple[str, ...]
    n_checked: int

    @property
    def ok(self) -> bool:
        """True when every manifest file is present and intact and nothing else is there."""
        return not (self.missing or self.extra or self.altered)

    def to_dict(self) -> dict:
        """The outcome as a JSON-ready dict (ok, the files missing, extra and altered, files checked)."""
        return {"ok": self.ok, "missing": list(self.missing), "extra": list(self.extra),
                "altered": list(self.altered), "n_checked": self.n_checked}

    def summary(self) -> str:
        """One line per problem, naming the files."""
        lines = []
        for label, names in (("missing", self.missing), ("extra", self.extra),
                             ("altered (checksum differs)", self.altered)):
            if names:
                shown = ", ".join(names[:10]) + (f" (+{len(names) - 10} more)" if len(names) > 10 else "")
                label = "altered or truncated (checksum differs)" if label.startswith("altered") else label
                lines.append(f"{len(names)} {label}: {shown}")
        return "; ".join(lines) if lines else f"all {self.n_checked} files verified"


def verify_dataset(folder: str | Path | None = None, *, manifest: dict[str, str] | None = None) -> VerifyResult:
    """Check ``folder/human`` and ``folder/generated`` file by file against the manifest
    (default: the project's ``demonstrations/``).

    Extra files are CSV (or any) files inside the two dataset folders that the manifest does
    not list.  Nothing is modified.

    >>> verify_dataset("/nonexistent").missing[:1]
    ('generated/RL_A_Lowercase.csv',)
    >>> import hlstudy as hl
    >>> hl.verify_dataset().summary()
    'all 104 files verified'
    """
    if folder is None:
        from hlstudy.paths import ProjectPaths

        folder = ProjectPaths.discover().demonstrations
    folder = Path(folder)
    manifest = read_manifest() if manifest is None else manifest
    present = {
        p.relative_to(folder).as_posix()
        for sub in DATASET_FOLDERS
        if (folder / sub).is_dir()
        for p in (folder / sub).rglob("*")
        if p.is_file()
    }
    missing = tuple(sorted(set(manifest) - present))
    extra = tuple(sorted(present - set(manifest)))
    altered = tuple(
        sorted(name for name in set(manifest) & present if sha256_of(folder / name) != manifest[name])
    )
    return VerifyResult(missing, extra, altered, n_checked=len(set(manifest) & present))


def folder_is_published(folder: str | Path) -> bool | None:
    """Whether a ``human/`` or ``generated/`` folder holds exactly the published files
    (None: a folder of another name, e.g. a retrained set, which the manifest does not cover).

    >>> folder_is_published("/nonexistent/human"), folder_is_published("/tmp/retrained")
    (False, None)
    """
    folder = Path(folder)
    if folder.name not in DATASET_FOLDERS:
        return None
    mine = {name: digest for name, digest in read_manifest().items() if name.startswith(f"{folder.name}/")}
    present = {f"{folder.name}/{p.relative_to(folder).as_posix()}" for p in folder.rglob("*") if p.is_file()} \
        if folder.is_dir() else set()
    return present == set(mine) and all(sha256_of(folder.parent / name) == digest for name, digest in mine.items())


@dataclass(frozen=True)
class DatasetState:
    """Whether the demonstration files are the published ones; ``problems`` says how not."""

    modified: bool = False
    problems: str = ""


def dataset_state(paths, allow_modified: bool = False) -> DatasetState:
    """Check a project's ``demonstrations/`` against the manifest before anything is
    computed from it (about 10 MB read); a missing, extra, truncated or altered file is a
    :class:`~hlstudy.errors.DatasetError` that lists them, unless ``allow_modified``
    (every output is then marked MODIFIED DATASET).

    >>> from hlstudy.paths import ProjectPaths
    >>> dataset_state(ProjectPaths.discover()).modified
    False
    """
    result = verify_dataset(paths.demonstrations)
    if result.ok:
        return DatasetState()
    if not allow_modified:
        raise DatasetError(f"{paths.demonstrations} is not the published dataset: {result.summary()}. Run "
                           "`hlstudy data fetch --force` to restore it, or pass --allow-modified-data to analyse "
                           "it anyway (every output then says MODIFIED DATASET)")
    return DatasetState(True, result.summary())


def _require_ok(result: VerifyResult, where: str) -> None:
    if not result.ok:
        raise DatasetError(f"{where}: {result.summary()}")


def _install(staged: Path, destination: Path) -> None:
    """Move verified ``staged/human`` and ``staged/generated`` into ``destination``."""
    destination.mkdir(parents=True, exist_ok=True)
    for sub in DATASET_FOLDERS:
        target = destination / sub
        if target.exists():
            shutil.rmtree(target)
        os.replace(staged / sub, target)


def copy_from_folder(source: str | Path, staging: Path) -> None:
    """Copy ``source/human`` and ``source/generated`` (laid out as the dataset) to ``staging``."""
    source = Path(source)
    for sub in DATASET_FOLDERS:
        if not (source / sub).is_dir():
            raise DatasetError(
                f"{source} does not look like the dataset: no folder {sub}/ "
                f"(expected {', '.join(d + '/' for d in DATASET_FOLDERS)})"
            )
        shutil.copytree(source / sub, staging / sub)


def download_archive(url: str, staging: Path, timeout_s: float = 60.0) -> None:
    """Download the pinned source archive and unpack its two CSV folders into ``staging``."""
    archive = staging / "source.tar.gz"
    try:
        with urllib.request.urlopen(url, timeout=timeout_s) as response, open(archive, "wb") as out:
            shutil.copyfileobj(response, out)
    except (urllib.error.URLError, OSError, TimeoutError) as exc:
        raise DatasetError(
            f"could not download the dataset from {url} ({exc}). Without network access, copy "
            "it from a local folder laid out as human/ and generated/: "
            "`hlstudy data fetch --from DIR` or set HLSTUDY_DATA_FROM=DIR"
        ) from exc
    try:
        with tarfile.open(archive, "r:gz") as tar:
            for member in tar.getmembers():
                parts = Path(member.name).parts
                if len(parts) == 3 and parts[1] in SOURCE_FOLDERS and member.isfile():
                    target = staging / SOURCE_FOLDERS[parts[1]] / parts[2]
                    target.parent.mkdir(parents=True, exist_ok=True)
                    with tar.extractfile(member) as src, open(target, "wb") as dst:
                        shutil.copyfileobj(src, dst)
    except tarfile.TarError as exc:
        raise DatasetError(f"the archive from {url} is not a readable tar.gz: {exc}") from exc
    archive.unlink()


def fetch_dataset(
    destination: str | Path,
    source_dir: str | Path | None = None,
    url: str = SOURCE_URL,
    manifest: dict[str, str] | None = None,
    force: bool = False,
) -> str:
    """Put the verified dataset into ``destination`` (``human/``, ``generated/``).

    ``source_dir`` (or ``HLSTUDY_DATA_FROM``) copies from a local folder instead of
    downloading.  An already complete, verified destination is left as it is unless
    ``force``.  Returns a one-line account of what was done.

    >>> import tempfile
    >>> from hlstudy.paths import ProjectPaths
    >>> fetch_dataset(tempfile.mkdtemp(), source_dir=ProjectPaths.discover().demonstrations).split(";")[-1]
    ' all 104 files verified'
    """
    destination = Path(destination)
    manifest = read_manifest() if manifest is None else manifest
    source_dir = source_dir or os.environ.get("HLSTUDY_DATA_FROM") or None
    if source_dir:
        missing = [sub for sub in DATASET_FOLDERS if not (Path(source_dir) / sub).is_dir()]
        if missing:
            raise DatasetError(f"{source_dir}: no folder {' and no folder '.join(f'{m}/' for m in missing)} (the "
                               "dataset to copy needs human/ and generated/)")
    if not force and verify_dataset(destination, manifest=manifest).ok:
        return f"dataset already present in {destination}; all {len(manifest)} files verified"
    destination.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".fetch-", dir=destination.parent) as tmp:
        staging = Path(tmp)
        if source_dir:
            copy_from_folder(source_dir, staging)
            origin = f"copied from {source_dir}"
        else:
            download_archive(url, staging)
            origin = f"downloaded {SOURCE_REPOSITORY}@{SOURCE_COMMIT[:12]}"
        result = verify_dataset(staging, manifest=manifest)
        _require_ok(result, f"the dataset {origin} does not match the manifest")
        _install(staging, destination)
    return f"{origin} into {destination}; {result.summary()}"
