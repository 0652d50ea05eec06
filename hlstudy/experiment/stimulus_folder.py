"""A folder of stimuli as ``hlstudy stimuli`` writes it: one file per character and
``stimuli.json`` describing them (format, size, frames per second, file per character)."""

from __future__ import annotations

import json
from pathlib import Path

from hlstudy.characters import CharacterError, parse_character
from hlstudy.errors import InputFileError
from hlstudy.stimuli import FORMATS

#: The largest canvas a stimulus may declare (px): a page shows one drawing at a time.
MAX_SIZE_PX = 4096


def check_description(about: dict, where: str | Path = "stimuli.json") -> None:
    """Refuse a stimulus description the experiment could not show as it says: a ``format``
    other than gif, mp4 or webm (any other text would turn the page's drawing into a video
    element), a ``size_px`` that is not a whole number of pixels, a duration that is not a
    number of seconds.

    >>> check_description({"format": "gif\\" onerror=\\"x", "size_px": 480, "characters": {}})
    Traceback (most recent call last):
    ...
    hlstudy.errors.InputFileError: stimuli.json: format 'gif" onerror="x' is not one of gif, mp4, webm
    """
    import math
    import numbers

    if about.get("format") not in FORMATS:
        raise InputFileError(where, f"format {about.get('format')!r} is not one of {', '.join(FORMATS)}")
    size = about.get("size_px")
    if isinstance(size, bool) or not isinstance(size, numbers.Integral) or not 1 <= size <= MAX_SIZE_PX:
        raise InputFileError(where, f"size_px {size!r} is not a whole number of pixels from 1 to {MAX_SIZE_PX}")
    entries = list((about.get("characters") or {}).items())
    entries += [(p.get("id"), p) for key in ("practice", "human") for p in about.get(key) or [] if isinstance(p, dict)]
    for name, entry in entries:
        duration = entry.get("duration_s", 0.0) if isinstance(entry, dict) else None
        if isinstance(duration, bool) or not isinstance(duration, numbers.Real) or not math.isfinite(duration) \
                or duration < 0:
            raise InputFileError(where, f"character {name!r}: duration_s {duration!r} is not a number of seconds")


def _plain_file(file: object) -> bool:
    """A file name inside the folder: text, no folder part, not hidden, no control character."""
    return (isinstance(file, str) and bool(file) and Path(file).name == file and not file.startswith(".")
            and not any(ord(c) < 32 or c in "\\\x7f" for c in file))


def read_stimulus_folder(folder: str | Path) -> tuple[dict[str, bytes], dict]:
    """(file name -> bytes, the description) of a stimulus folder, every listed file checked.

    >>> read_stimulus_folder("/nowhere")
    Traceback (most recent call last):
    ...
    hlstudy.errors.InputFileError: /nowhere/stimuli.json: no stimuli.json: a stimulus folder is what ...
    """
    folder = Path(folder)
    described = folder / "stimuli.json"
    if not described.is_file():
        raise InputFileError(described, "no stimuli.json: a stimulus folder is what `hlstudy stimuli --out DIR` writes")
    try:
        about = json.loads(described.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputFileError(described, f"not readable JSON: {exc}") from None
    if not isinstance(about, dict) or not isinstance(about.get("characters"), dict) or not about["characters"]:
        raise InputFileError(described, "lists no characters")
    for key in ("format", "size_px"):
        if key not in about:
            raise InputFileError(described, f"has no {key!r}")
    check_description(about, described)
    files: dict[str, bytes] = {}
    for key, what in (("practice", "practice stimulus"), ("human", "human stimulus")):
        listed = about.get(key, [])
        if not isinstance(listed, list) or not all(isinstance(p, dict) for p in listed):
            raise InputFileError(described, f"{key!r} is not a list of {what.replace('stimulus', 'stimuli')}")
        for k, entry in enumerate(listed, start=1):
            file = entry.get("file")
            if not _plain_file(file) or not isinstance(entry.get("id"), str):
                raise InputFileError(described, f"{what} {k}: no id, or {file!r} is not a plain file name")
            if key == "human":
                try:
                    parse_character(str(entry.get("character", "")))
                except CharacterError as exc:
                    raise InputFileError(described, f"{what} {entry['id']!r}: {exc}") from None
            if not (folder / file).is_file():
                raise InputFileError(folder / file, f"the {what} {entry['id']!r} listed in stimuli.json is missing")
            files[file] = (folder / file).read_bytes()
    for name, entry in about["characters"].items():
        try:
            parse_character(name)
        except CharacterError as exc:
            raise InputFileError(described, f"character {name!r}: {exc}") from None
        file = entry.get("file") if isinstance(entry, dict) else None
        if not _plain_file(file):
            raise InputFileError(described, f"character {name!r}: {file!r} is not a plain file name")
        path = folder / file
        if not path.is_file():
            raise InputFileError(path, f"the stimulus of {name} listed in stimuli.json is missing")
        files[file] = path.read_bytes()
    return files, about
