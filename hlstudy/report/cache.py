"""Incremental report runs: fingerprints of each step's code and inputs, and the cache.

A step's *fingerprint* is the SHA-256 of the package's source code, the step's name, the
cohort selection and the bytes of every input file it reads (the dataset, the selected
cohorts' folders, the codebook).  ``<out>/.report-cache.json`` keeps per step its
fingerprint, the SHA-256 of each file it wrote, its notes and its report section; a step
whose fingerprint is unchanged and whose outputs are all present and unmodified is skipped,
and the report shows its kept section.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from hlstudy.atomic import write_bytes_atomic
from hlstudy.containment import plain_name
from hlstudy.hashing import sha256_file
from hlstudy.report.context import ReportContext, Step

CACHE_FILE = ".report-cache.json"
PACKAGE = Path(__file__).resolve().parents[1]


def files_under(path: Path) -> list[Path]:
    """``path`` itself if it is a file, else every file below it (sorted; no ``__pycache__``).

    >>> files_under(Path("/nonexistent"))
    []
    """
    if path.is_file():
        return [path]
    if path.is_dir():
        return sorted(p for p in path.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
    return []


def code_fingerprint() -> str:
    """SHA-256 over the package's own source files (a code change redoes every step)."""
    digest = hashlib.sha256()
    for path in files_under(PACKAGE):
        if path.suffix in (".py", ".sha256", ".toml"):
            digest.update(str(path.relative_to(PACKAGE)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def step_fingerprint(step: Step, ctx: ReportContext, code: str) -> str:
    """SHA-256 of the code, the step's name, its settings and every input file (names and bytes).

    >>> from hlstudy.paths import ProjectPaths
    >>> from hlstudy.report.plan import STEPS
    >>> len(step_fingerprint(STEPS[0], ReportContext(ProjectPaths.at("."), Path("figures"), None), "code"))
    64
    """
    digest = hashlib.sha256(f"{code}\n{step.name}\n".encode())
    for item in step.inputs(ctx):
        if isinstance(item, str):
            digest.update(f"setting {item}\n".encode())
            continue
        root = Path(item)
        for path in files_under(root):
            # Names relative to the input folder, so a clone elsewhere has the same fingerprint.
            name = root.name if path == root else f"{root.name}/{path.relative_to(root)}"
            digest.update(f"{name}\n".encode())
            digest.update(sha256_file(path).encode())
    return digest.hexdigest()


def load_cache(out: Path) -> dict:
    """The cache of the last run into ``out`` (empty if there is none or it is unreadable).

    Only what a report could have written is kept: a step whose outputs are not a table of
    plain names inside ``out`` (``"../../victim/notes.txt"``) is dropped, so nothing it
    names is ever checked or removed.
    """
    try:
        cache = json.loads((out / CACHE_FILE).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return {}
    if not isinstance(cache, dict):
        return {}
    return {str(step): entry for step, entry in cache.items()
            if isinstance(entry, dict) and isinstance(entry.get("outputs", {}), dict)
            and all(plain_name(name) is not None and isinstance(digest, str)
                    for name, digest in entry.get("outputs", {}).items())}


def save_cache(out: Path, cache: dict) -> None:
    """Write the cache atomically."""
    write_bytes_atomic(out / CACHE_FILE, (json.dumps(cache, indent=1, sort_keys=True) + "\n").encode())


def outputs_intact(entry: dict, out: Path) -> bool:
    """True if every file a cached step wrote is there with the bytes it wrote."""
    files = entry.get("outputs", {})
    return bool(files) and all((out / name).is_file() and not (out / name).is_symlink()
                               and sha256_file(out / name) == digest
                               for name, digest in files.items())
