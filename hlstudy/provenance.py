"""Where data came from, carried with the data: simulated or real ratings, which cohorts,
whether the dataset was the published one.

Loaders attach a :class:`Provenance` to the frames they return
(``frame.attrs["hlstudy"]``; pandas keeps ``attrs`` through copies, selections and most
transformations).  Analyses never take a ``simulated=`` flag: they carry their inputs'
provenance into their results, and tables, figures and reports read it where they are
written and mark them (SIMULATED, MODIFIED DATASET).
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

ATTRS_KEY = "hlstudy"
#: The word every table, figure and report built on simulated ratings carries.
SIMULATED_MARK = "SIMULATED"


@dataclass(frozen=True)
class Provenance:
    """What every output built on some data must say about them.

    >>> Provenance(simulated=True, cohorts=("a",)).combine(Provenance(cohorts=("b",)))
    Provenance(simulated=True, cohorts=('a', 'b'), modified_dataset=False)
    """

    simulated: bool = False
    cohorts: tuple[str, ...] = ()
    modified_dataset: bool = False

    def sentence(self, what: str = "ratings") -> str:
        """What the data are, in one sentence for a notebook or a log.

        >>> Provenance(simulated=True, cohorts=("simulated-paper",)).sentence()
        "SIMULATED ratings (cohort simulated-paper): from hlstudy's seeded simulator, not from raters."
        >>> Provenance(cohorts=("lab-a", "lab-b")).sentence()
        'Real ratings of cohorts lab-a, lab-b.'
        """
        names = ", ".join(self.cohorts) or "none named"
        label = "cohort" if len(self.cohorts) == 1 else "cohorts"
        if self.simulated:
            return f"SIMULATED {what} ({label} {names}): from hlstudy's seeded simulator, not from raters."
        return f"Real {what} of {label} {names}."

    def combine(self, other: Provenance) -> Provenance:
        """The provenance of something computed from both."""
        cohorts = tuple(dict.fromkeys((*self.cohorts, *other.cohorts)))
        return Provenance(self.simulated or other.simulated, cohorts, self.modified_dataset or other.modified_dataset)


def provenance_of(*items: object) -> Provenance:
    """The combined provenance of frames (or objects with a ``provenance``); none is real data.

    >>> frame = with_provenance(pd.DataFrame({"score": [50.0]}), Provenance(simulated=True))
    >>> provenance_of(frame.head(1)).simulated, provenance_of(pd.DataFrame()).simulated
    (True, False)
    """
    out = Provenance()
    for item in items:
        found = item.attrs.get(ATTRS_KEY) if isinstance(item, pd.DataFrame) else getattr(item, "provenance", None)
        if isinstance(found, Provenance):
            out = out.combine(found)
    return out


def with_provenance(frame: pd.DataFrame, provenance: Provenance) -> pd.DataFrame:
    """``frame`` (the same object) carrying ``provenance``."""
    frame.attrs[ATTRS_KEY] = provenance
    return frame
