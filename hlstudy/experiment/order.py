"""The per-participant trial order of the rating experiment, the same in Python and in the
browser (``templates/experiment.js`` implements these three functions line for line).

The participant id (UTF-8) is hashed with 32-bit FNV-1a into a seed; mulberry32 (a 32-bit
generator with full period) draws from it; a Fisher-Yates shuffle orders the characters.
Every step is integer arithmetic on 32-bit words and one division by 2**32, exact in a
JavaScript double, so a participant sees the order :func:`trial_order` gives here, on any
browser, and the same id always gives the same order.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

_MASK = 0xFFFFFFFF
#: The seed of the familiarisation stimuli's choice (the same for every participant).
PRACTICE_SEED = "practice"


def participant_seed(participant: str) -> int:
    """32-bit FNV-1a hash of the participant id's UTF-8 bytes.

    >>> participant_seed(""), participant_seed("a")
    (2166136261, 3826002220)
    """
    h = 0x811C9DC5
    for byte in participant.encode("utf-8"):
        h = ((h ^ byte) * 0x01000193) & _MASK
    return h


def _imul(a: int, b: int) -> int:
    """JavaScript's Math.imul on unsigned words (the low 32 bits of the product)."""
    return (a * b) & _MASK


def mulberry32(seed: int) -> Iterator[float]:
    """Uniform numbers in [0, 1) from a 32-bit seed (each a multiple of 2**-32).

    >>> g = mulberry32(1); round(next(g), 10), round(next(g), 10)
    (0.6270739406, 0.0027357212)
    """
    state = seed & _MASK
    while True:
        state = (state + 0x6D2B79F5) & _MASK
        t = state
        t = _imul(t ^ (t >> 15), t | 1)
        t ^= (t + _imul(t ^ (t >> 7), t | 61)) & _MASK
        yield ((t ^ (t >> 14)) & _MASK) / 4294967296


def trial_order(participant: str, characters: Sequence[str]) -> list[str]:
    """``characters`` in the order this participant rates them in the browser experiment.

    Parameters
    ----------
    participant : str
        The participant id as the experiment got it (``?participant=...``).
    characters : sequence of str
        The characters in the experiment's order (``config.js``'s ``characters``).

    Returns
    -------
    list of str
        The same characters, shuffled by Fisher-Yates from the end with mulberry32 seeded
        by the id's FNV-1a hash (what ``experiment.js`` does).

    Examples
    --------
    >>> trial_order("P01", ["A", "B", "C", "D"]) == trial_order("P01", ["A", "B", "C", "D"])
    True
    >>> sorted(trial_order("P02", ["A", "B", "C", "D"]))
    ['A', 'B', 'C', 'D']
    """
    order = list(characters)
    draw = mulberry32(participant_seed(participant))
    for i in range(len(order) - 1, 0, -1):
        j = int(next(draw) * (i + 1))
        order[i], order[j] = order[j], order[i]
    return order
