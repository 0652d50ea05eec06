"""The registry of the study's 52 characters (26 Latin letters x Uppercase/Lowercase).

Every other module takes character ids, glyphs and the display order from here; no module
spells the alphabet again.  Ids are the dataset's own file names (``A_Uppercase``; the
lowercase ``a`` is ``A_Lowercase``).  The order is the one of the paper's Fig. 6: ``A, a,
B, b, ..., Z, z``.
"""

from __future__ import annotations

import re
import string
from dataclasses import dataclass

import pandas as pd

from hlstudy.errors import HlstudyError

CASES: tuple[str, str] = ("Uppercase", "Lowercase")


@dataclass(frozen=True, order=True)
class Character:
    """One character-case combination.

    Attributes
    ----------
    order : position in the registry (0..51, ``A, a, B, b, ...``).
    letter : the upper-case letter ``"A"``..``"Z"``.
    case : ``"Uppercase"`` or ``"Lowercase"``.
    """

    order: int
    letter: str
    case: str

    @property
    def char_id(self) -> str:
        """The dataset's id, e.g. ``"A_Lowercase"``."""
        return f"{self.letter}_{self.case}"

    @property
    def glyph(self) -> str:
        """The printed glyph, e.g. ``"a"`` for ``A_Lowercase``."""
        return self.letter if self.case == "Uppercase" else self.letter.lower()


CHARACTERS: tuple[Character, ...] = tuple(
    Character(order=2 * i + j, letter=letter, case=case)
    for i, letter in enumerate(string.ascii_uppercase)
    for j, case in enumerate(CASES)
)
CHAR_IDS: tuple[str, ...] = tuple(c.char_id for c in CHARACTERS)
_BY_ID = {c.char_id: c for c in CHARACTERS}

_CASE_WORDS = {
    "uppercase": "Uppercase", "upper": "Uppercase", "u": "Uppercase", "uc": "Uppercase",
    "capital": "Uppercase", "majuscule": "Uppercase",
    "lowercase": "Lowercase", "lower": "Lowercase", "l": "Lowercase", "lc": "Lowercase",
    "small": "Lowercase", "minuscule": "Lowercase",
}
# "A_Uppercase", "A_upper", "A-lower", "A (uppercase)", "A upper", "RL_A_Uppercase"
_SPELLING = re.compile(
    r"^(?:RL_)?(?P<letter>[A-Za-z])\s*(?:[_\-\s]\s*\(?|\()\s*(?P<case>[A-Za-z]+(?:[\s_-]?case)?)\s*\)?$",
    re.IGNORECASE,
)


class CharacterError(HlstudyError, ValueError):
    """A character name that the registry cannot resolve unambiguously."""


def get_character(char_id: str) -> Character:
    """Return the registry entry of a canonical id.

    >>> get_character("B_Lowercase").glyph
    'b'
    """
    try:
        return _BY_ID[char_id]
    except KeyError:
        raise CharacterError(
            f"unknown character id {char_id!r}; expected one of A_Uppercase ... Z_Lowercase"
        ) from None


def normalise_case(value: str) -> str:
    """Map a case spelling (``"upper"``, ``"Lowercase"``, ``"lc"``, ...) to a registry case.

    >>> normalise_case("upper")
    'Uppercase'
    """
    key = re.sub(r"[\s_-]+", "", str(value).strip().lower())
    if key not in _CASE_WORDS:
        raise CharacterError(
            f"unknown case {value!r}; expected Uppercase/Lowercase (or upper/lower)"
        )
    return _CASE_WORDS[key]


def parse_character(spelling: str, case: str | None = None) -> str:
    """Resolve any accepted spelling of a character to its canonical id.

    Accepted: ``A_Uppercase``, ``A_upper``, ``A (uppercase)``, ``A upper``, ``A (upper case)``,
    ``RL_A_Uppercase``, or a single glyph (``"A"``, ``"a"``) **only** together with an explicit ``case`` (the
    glyph's own shape is not trusted: exports often upper-case everything).  A lowercase
    glyph labelled uppercase (``a_upper``, or ``b`` with case ``upper``), or anything else
    that is ambiguous, is an error.

    >>> parse_character("A (lowercase)")
    'A_Lowercase'
    >>> parse_character("b", case="lower")
    'B_Lowercase'
    """
    text = str(spelling).strip()
    match = _SPELLING.match(text)
    if match:
        found_case = normalise_case(match["case"])
        if case is not None and normalise_case(case) != found_case:
            raise CharacterError(f"character {spelling!r} contradicts its case column {case!r}")
        # "A_lower" is the dataset's own spelling, but a lowercase glyph labelled upper
        # ("a_upper") says two different things: refuse it rather than pick one.
        if match["letter"].islower() and found_case == "Uppercase":
            raise CharacterError(f"character {spelling!r} is a lowercase glyph labelled uppercase; "
                                 f"write {match['letter'].upper()}_Uppercase or {match['letter']}_lower")
        return f"{match['letter'].upper()}_{found_case}"
    if len(text) == 1 and text.isalpha() and text.isascii():
        if case is None:
            raise CharacterError(
                f"character {spelling!r} is a bare glyph; its case is ambiguous without a "
                "case column (write A_Uppercase / A_Lowercase, or add a case column)"
            )
        given = normalise_case(case)
        shape = "Uppercase" if text.isupper() else "Lowercase"
        # An all-caps glyph with a 'Lowercase' case column is common in exports; a lowercase
        # glyph labelled Uppercase is a contradiction.
        if shape == "Lowercase" and given == "Uppercase":
            raise CharacterError(f"glyph {spelling!r} contradicts its case column {case!r}")
        return f"{text.upper()}_{given}"
    raise CharacterError(
        f"cannot read character {spelling!r}; write it as A_Uppercase, A_upper, "
        "'A (uppercase)', or a glyph with a case column"
    )


def registry_frame() -> pd.DataFrame:
    """The registry as a frame: char_id, letter, case, glyph, order (one row per character).

    >>> registry_frame().shape
    (52, 5)
    """
    return pd.DataFrame(
        {
            "char_id": CHAR_IDS,
            "letter": [c.letter for c in CHARACTERS],
            "case": [c.case for c in CHARACTERS],
            "glyph": [c.glyph for c in CHARACTERS],
            "order": [c.order for c in CHARACTERS],
        }
    )


def char_id_categorical(values: pd.Series | list[str]) -> pd.Categorical:
    """Character ids as an ordered categorical in registry order (sorts like Fig. 6).

    >>> list(char_id_categorical(["B_Uppercase", "A_Lowercase"]).categories[:2])
    ['A_Uppercase', 'A_Lowercase']
    """
    return pd.Categorical(values, categories=list(CHAR_IDS), ordered=True)
