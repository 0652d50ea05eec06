"""The denominator-df methods, under the names R users spell them (lmerTest's ``ddf``, emmeans'
``lmer.df``): Satterthwaite's and Kenward-Roger's."""

from __future__ import annotations

from hlstudy.models.design import ModelError

#: hlstudy's names of the methods.
DDF_METHODS = ("satterthwaite", "kenward-roger")
_SPELLINGS = {"satterthwaite": "satterthwaite", "satt": "satterthwaite", "kenward-roger": "kenward-roger",
              "kenwardroger": "kenward-roger", "kr": "kenward-roger", "kenward": "kenward-roger"}


def ddf_method(name: object) -> str:
    """The method ``name`` means, in any case and spelling R uses (``"Satterthwaite"``,
    ``"Kenward-Roger"``, ``"KR"``, ``"kenward_roger"``); anything else a :class:`ModelError` that
    lists the choices (lmerTest's ``"lme4"``: the F statistics without df, pointed to Satterthwaite).

    >>> ddf_method("Kenward-Roger"), ddf_method("KR"), ddf_method("Satterthwaite")
    ('kenward-roger', 'kenward-roger', 'satterthwaite')
    """
    key = str(name).strip().lower().replace("_", "-").replace(" ", "-")
    if key in _SPELLINGS or key.replace("-", "") in _SPELLINGS:
        return _SPELLINGS.get(key, _SPELLINGS.get(key.replace("-", "")))
    if key == "lme4":
        raise ModelError("ddf='lme4' (lmerTest: lme4's F statistics without df or p) is not offered: hlstudy "
                         "gives each F its df; use ddf='Satterthwaite' (lmerTest's default) or 'Kenward-Roger'")
    raise ModelError(f"unknown ddf {name!r}: choose 'Satterthwaite' or 'Kenward-Roger' (any case; 'KR' too)")
