import pytest
from hypothesis import given
from hypothesis import strategies as st

from hlstudy.characters import (
    CHAR_IDS,
    CHARACTERS,
    CharacterError,
    get_character,
    parse_character,
    registry_frame,
)


def test_registry_has_52_in_paper_order():
    assert len(CHARACTERS) == 52 == len(set(CHAR_IDS))
    assert CHAR_IDS[:4] == ("A_Uppercase", "A_Lowercase", "B_Uppercase", "B_Lowercase")
    assert CHAR_IDS[-1] == "Z_Lowercase"
    assert [c.glyph for c in CHARACTERS[:4]] == ["A", "a", "B", "b"]
    frame = registry_frame()
    assert frame["order"].tolist() == list(range(52))
    assert (frame.groupby("case").size() == 26).all()


@pytest.mark.parametrize(
    "spelling, case, expected",
    [
        ("A_Uppercase", None, "A_Uppercase"),
        ("A_upper", None, "A_Uppercase"),
        ("a_lower", None, "A_Lowercase"),
        ("A (uppercase)", None, "A_Uppercase"),
        ("q (Lowercase)", None, "Q_Lowercase"),
        ("RL_Z_Lowercase", None, "Z_Lowercase"),
        (" B-lower ", None, "B_Lowercase"),
        ("b", "lower", "B_Lowercase"),
        ("B", "Lowercase", "B_Lowercase"),
        ("B", "upper", "B_Uppercase"),
        ("A (upper case)", None, "A_Uppercase"),
        ("g_Lower-Case", None, "G_Lowercase"),
    ],
)
def test_parse_accepts_the_documented_spellings(spelling, case, expected):
    assert parse_character(spelling, case) == expected


@pytest.mark.parametrize(
    "spelling, case, message",
    [
        ("a", None, "ambiguous"),
        ("A", None, "ambiguous"),
        ("b", "upper", "contradicts"),
        ("a_upper", None, "lowercase glyph labelled uppercase"),
        ("RL_q_Uppercase", None, "lowercase glyph labelled uppercase"),
        ("A_upper", "lower", "contradicts"),
        ("AA", None, "cannot read"),
        ("A_middle", None, "unknown case"),
        ("7", "upper", "cannot read"),
    ],
)
def test_parse_refuses_ambiguity(spelling, case, message):
    with pytest.raises(CharacterError, match=message):
        parse_character(spelling, case)


def test_unknown_id():
    with pytest.raises(CharacterError, match="unknown character id"):
        get_character("AE_Uppercase")


@given(st.sampled_from(CHARACTERS), st.sampled_from(["_", " ", "-"]),
       st.sampled_from(["{}", "({})"]), st.booleans())
def test_every_spelling_round_trips(character, sep, wrap, short):
    case = character.case.lower()[:5] if short else character.case
    text = f"{character.letter}{sep}{wrap.format(case)}"
    assert parse_character(text) == character.char_id
    assert parse_character(f"{character.glyph}{sep}{wrap.format(case)}") == character.char_id
    assert parse_character(character.glyph, character.case) == character.char_id
