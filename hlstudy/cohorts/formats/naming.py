"""Which character does a column, a question or a stimulus name?  And the ``--map`` files.

Exports name the rated character in many ways: a column ``A_Uppercase``, a Qualtrics
question text ``How human-like was the writing? - A (uppercase)``, a jsPsych stimulus
``<video src="stimuli/RL_A_Uppercase.mp4">`` or ``["stimuli/a_lower.webm"]``, a PsychoPy
condition ``movies/RL_b_Lowercase.mp4``.  :func:`character_named_by` reads them in this
order, and the first that names anything decides:

1. the whole text is a registry spelling (``A_upper``, ``A (uppercase)``, ...);
2. file names in it (``src="..."``, JSON lists, paths): each file's stem is a spelling;
3. inside free text, a letter joined to a case word by ``_`` or ``-``, or followed by the
   case in parentheses (``A (uppercase)``); a bare space is not enough inside a sentence
   ("rate a lower value" names nothing).

Naming two different characters is ambiguous and an error; naming none is ``None`` (the
caller lists such columns and points to ``--map``).  A map file (``column,character`` or
``stimulus,character``) overrides all of this; its keys match the text exactly, or a file
name's base name or stem.  ``ignore`` as the character marks a column to leave out.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from hlstudy.characters import CharacterError, parse_character
from hlstudy.errors import HlstudyError, InputFileError

IGNORE = "ignore"
_CASE_WORD = r"upper[\s_-]?case|lower[\s_-]?case|upper|lower|capital|small|majuscule|minuscule"
_IN_TEXT = re.compile(
    r"(?<![A-Za-z0-9])(?:RL_)?(?P<letter>[A-Za-z])"
    rf"(?:[_-](?P<case1>{_CASE_WORD})|\s*\(\s*(?P<case2>{_CASE_WORD})\s*\))(?![A-Za-z])",
    re.IGNORECASE,
)
_FILE = re.compile(r"[\w./\\-]+\.(?:mp4|webm|ogv|ogg|mov|avi|mkv|gif|png|jpe?g|svg|webp|html?|csv)\b", re.IGNORECASE)


class AmbiguousName(HlstudyError):
    """A text that names more than one character."""

    def __init__(self, text: str, found: list[str]) -> None:
        super().__init__(f"{text!r} names several characters: {found}")
        self.text = text
        self.found = found


def _parse(text: str) -> str | None:
    try:
        return parse_character(text)
    except CharacterError as exc:
        if "lowercase glyph labelled uppercase" in str(exc):
            raise
        return None


def _file_stems(text: str) -> list[str]:
    candidates: list[str] = []
    stripped = text.strip()
    if stripped.startswith("["):
        try:
            items = json.loads(stripped)
        except json.JSONDecodeError:
            items = None
        if isinstance(items, list):
            candidates += [str(i) for i in items]
    candidates += _FILE.findall(text)
    stems = []
    for candidate in candidates:
        name = PurePosixPath(candidate.replace("\\", "/")).name
        stems.append(name.rsplit(".", 1)[0] if "." in name else name)
    return stems


def character_named_by(text: str) -> str | None:
    """The character that ``text`` names unambiguously, or None (see the module docstring).

    >>> character_named_by("How human-like was the writing? - A (uppercase)")
    'A_Uppercase'
    >>> character_named_by('<video src="stimuli/RL_b_Lowercase.mp4" autoplay></video>')
    'B_Lowercase'
    >>> character_named_by('["stimuli/a_lower.mp4", "stimuli/a_lower.webm"]'), character_named_by("Q12_1")
    ('A_Lowercase', None)
    """
    text = str(text).strip()
    if not text:
        return None
    whole = _parse(text)
    if whole:
        return whole
    for found in ([_parse(s) for s in _file_stems(text)],
                  [_match_to_id(m) for m in _IN_TEXT.finditer(text)]):
        distinct = sorted({f for f in found if f})
        if len(distinct) > 1:
            raise AmbiguousName(text, distinct)
        if distinct:
            return distinct[0]
    return None


def _match_to_id(match: re.Match) -> str | None:
    case = re.sub(r"[\s_-]+", "", match["case1"] or match["case2"])
    return _parse(f"{match['letter']}_{case}")


@dataclass(frozen=True)
class NameMap:
    """A two-column map file: export column / stimulus / question -> target name.

    ``targets`` are canonical character ids (character maps) or codebook item names
    (questionnaire maps), or :data:`IGNORE`.
    """

    path: Path
    entries: dict[str, str]

    def _by_file_name(self) -> dict[str, str]:
        """Keys reduced to a file's base name and stem (``stimuli/a.mp4`` -> ``a.mp4``, ``a``),
        only where that names one target."""
        variants: dict[str, set[str]] = {}
        for key, target in self.entries.items():
            name = PurePosixPath(key.replace("\\", "/")).name
            for variant in {name, name.rsplit(".", 1)[0]}:
                variants.setdefault(variant, set()).add(target)
        return {k: next(iter(v)) for k, v in variants.items() if len(v) == 1}

    def lookup(self, texts: list[str]) -> str | None:
        """The target of the first text that the map names: exactly, or by a file's base
        name or stem on either side (``clip01.mp4`` finds ``stimuli/clip01.mp4``)."""
        by_file = None
        for text in texts:
            text = str(text).strip()
            if text in self.entries:
                return self.entries[text]
            names = [PurePosixPath(c.replace("\\", "/")).name for c in _FILE.findall(text)] + _file_stems(text)
            if names:
                by_file = by_file if by_file is not None else self._by_file_name()
                for name in names:
                    if name in by_file:
                        return by_file[name]
        return None


def read_map(path: str | Path, kind: str, codebook: dict | None = None) -> NameMap:
    """Read a ``--map`` (``kind="character"``) or ``--questionnaire-map`` (``kind="item"``) file.

    The file is a CSV with a header; the first column holds the export's names, the
    second the target (a character in any registry spelling, or a codebook item name;
    ``ignore`` leaves the column out).  Unknown targets and duplicate keys are errors.
    """
    from hlstudy.cohorts.formats.text import read_grid

    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, "no such file" if not path.exists() else "is not a file")
    grid = read_grid(path)
    cells = grid.cells
    if cells.shape[1] < 2 or len(cells) < 2:
        expected = "column,character" if kind == "character" else "column,item"
        raise InputFileError(path, f"a map needs a header and two columns ({expected})")
    entries: dict[str, str] = {}
    header = [str(c).strip() for c in cells.iloc[0]]
    for i in range(1, len(cells)):
        key, target = str(cells.iat[i, 0]).strip(), str(cells.iat[i, 1]).strip()
        row, line = i, int(grid.lines[i])
        if not key:
            raise InputFileError(path, "empty name in the first column", row=row, column=header[0], line=line)
        if key in entries:
            raise InputFileError(path, f"{key!r} is mapped twice", row=row, column=header[0], line=line)
        if target.lower() == IGNORE:
            entries[key] = IGNORE
        elif kind == "character":
            try:
                entries[key] = parse_character(target)
            except CharacterError as exc:
                raise InputFileError(path, str(exc), row=row, column=header[1], line=line) from None
        else:
            known = list(codebook or {})
            if target not in known:
                raise InputFileError(path, f"{target!r} is not a codebook item; items: {', '.join(known)} "
                                           f"(or {IGNORE})", row=row, column=header[1], line=line)
            entries[key] = target
    return NameMap(path, entries)
