"""A folder of stimuli as ``hlstudy stimuli`` writes it: one file per character and
``stimuli.json`` describing them (format, size, frames per second, file per character)."""

from __future__ import annotations

import json
from pathlib import Path

from hlstudy.characters import CharacterError, parse_character
from hlstudy.errors import InputFileError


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
    files: dict[str, bytes] = {}
    for name, entry in about["characters"].items():
        try:
            parse_character(name)
        except CharacterError as exc:
            raise InputFileError(described, f"character {name!r}: {exc}") from None
        file = entry.get("file") if isinstance(entry, dict) else None
        if not file or Path(file).name != file:
            raise InputFileError(described, f"character {name!r}: no plain file name")
        path = folder / file
        if not path.is_file():
            raise InputFileError(path, f"the stimulus of {name} listed in stimuli.json is missing")
        files[file] = path.read_bytes()
    return files, about
