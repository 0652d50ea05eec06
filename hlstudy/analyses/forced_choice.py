"""Human or robot? The analysis of a forced-choice cohort: raters shown robot trajectories and human
demonstrations drawn the same way answer "Was this written by a human or by a robot?".

The tidy frame has one row per answer: ``rater``, ``stimulus`` (one drawing), ``char_id`` (its
character), ``source`` (``human`` or ``robot``: who wrote it) and ``answer`` (1 when the rater judged
it human, else 0), optionally ``confidence``.  The analysis:

* the share judged human per character and source, with Wilson 95 % intervals;
* ``answer ~ source + (1 | rater) + (1 | stimulus)``, binomial, logit (:func:`hlstudy.glmer`): the
  coefficient ``sourcerobot`` is the log odds of a robot drawing being judged human against a
  human one's; its exponent, with the Wald interval, is the odds ratio (1: raters cannot tell them
  apart);
* which trajectory features go with a robot drawing being judged human (:func:`link_judged_human`):
  per feature, ``answer ~ z(feature) + (1 | rater) + (1 | stimulus)`` on the robot drawings' answers
  (the log odds per SD of the feature across characters, Wald CI, p, Benjamini-Hochberg across
  features) and the Spearman correlation of each character's share judged human with the feature;
* per rater, signal detection with the human drawings as the signal: hit rate H = P(judged human |
  human), false-alarm rate F = P(judged human | robot), each with the log-linear correction
  (Hautus 1995: (count + 0.5) / (n + 1), so that rates of 0 and 1 stay finite), sensitivity
  d' = z(H) - z(F) and criterion c = -(z(H) + z(F)) / 2 (negative: a bias towards "human").

Reference: Hautus, M. J. (1995). Corrections for extreme proportions and their biasing effects on
estimated values of d'. Behavior Research Methods, Instruments, & Computers 27(1), 46-51.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import special

from hlstudy.display import counted
from hlstudy.models.design import ModelError
from hlstudy.models.glmer import GeneralizedLinearMixedFit, glmer
from hlstudy.provenance import provenance_of
from hlstudy.results import Result, json_ready

#: The two sources, the reference first: the robot's odds are compared with the human drawings'.
SOURCES = ("human", "robot")
#: The model of every forced-choice cohort.
FORMULA = "answer ~ source + (1 | rater) + (1 | stimulus)"
Z_95 = 1.959963984540054


def wilson_interval(successes: np.ndarray, n: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson's score interval of a proportion.

    >>> [round(float(v[0]), 4) for v in wilson_interval(np.array([8]), np.array([10]))]
    [0.4902, 0.9433]
    >>> low, high = wilson_interval(np.array([0, 3]), np.array([3, 3]))
    >>> float(low[0]), float(high[1])
    (0.0, 1.0)
    """
    z = special.ndtri(0.5 + level / 2)
    n = np.asarray(n, dtype=float)
    p = np.asarray(successes, dtype=float) / n
    centre = (p + z ** 2 / (2 * n)) / (1 + z ** 2 / n)
    half = z * np.sqrt(p * (1 - p) / n + z ** 2 / (4 * n ** 2)) / (1 + z ** 2 / n)
    # at a share of 0 or 1 the bound is the share itself: rounding must not put it on the wrong side
    return np.minimum(centre - half, p), np.maximum(centre + half, p)


def check_answers(answers: pd.DataFrame) -> pd.DataFrame:
    """The tidy frame with ``answer`` as 0/1 and ``source`` as a Categorical (human, robot), or an
    error naming the column and the first row that does not fit."""
    missing = [c for c in ("rater", "stimulus", "char_id", "source", "answer") if c not in answers.columns]
    if missing:
        raise ModelError(f"a forced-choice frame needs the columns rater, stimulus, char_id, source, answer; "
                         f"missing: {', '.join(missing)}")
    source = answers["source"].astype(str).str.lower()
    bad = ~source.isin(SOURCES)
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise ModelError(f"source {answers['source'].iloc[i]!r} (row {i + 1}, column 'source'): a drawing's source is "
                         "'human' or 'robot'")
    answer = answers["answer"]
    if not (pd.api.types.is_numeric_dtype(answer) or pd.api.types.is_bool_dtype(answer)):
        text = answer.astype(str).str.lower()
        values = text.map({"human": 1.0, "robot": 0.0, "1": 1.0, "0": 0.0, "true": 1.0, "false": 0.0})
    else:
        values = pd.to_numeric(answer, errors="coerce").astype(float)
    bad = values.isna() | ~values.isin([0.0, 1.0])
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise ModelError(f"answer {answer.iloc[i]!r} (row {i + 1}, column 'answer'): an answer is 1 (judged human) or "
                         "0 (judged robot), or the words human / robot")
    return answers.assign(source=pd.Categorical(source, categories=list(SOURCES)), answer=values.astype(int),
                          rater=answers["rater"].astype(str), stimulus=answers["stimulus"].astype(str))


def judged_human_shares(answers: pd.DataFrame) -> pd.DataFrame:
    """Per character and source: answers ``n``, ``judged_human`` (count), ``share`` and its Wilson 95 %
    interval (``ci_low``, ``ci_high``).

    >>> d = pd.DataFrame({"rater": ["a", "b", "a", "b"], "stimulus": ["s1", "s1", "s2", "s2"],
    ...                   "char_id": ["A_Uppercase"] * 4, "source": ["robot", "robot", "human", "human"],
    ...                   "answer": [1, 0, 1, 1]})
    >>> judged_human_shares(d)[["source", "n", "share"]].values.tolist()
    [['human', 2, 1.0], ['robot', 2, 0.5]]
    """
    data = check_answers(answers)
    table = (data.groupby(["char_id", "source"], observed=True, sort=True)["answer"]
             .agg(n="size", judged_human="sum").reset_index())
    table["share"] = table["judged_human"] / table["n"]
    table["ci_low"], table["ci_high"] = wilson_interval(table["judged_human"].to_numpy(), table["n"].to_numpy())
    table["source"] = table["source"].astype(str)
    return table


def signal_detection(answers: pd.DataFrame) -> pd.DataFrame:
    """Per rater: the human and robot drawings answered, hits and false alarms, their rates with
    the log-linear correction, ``d_prime`` and ``criterion`` (module docstring).

    >>> d = pd.DataFrame({"rater": ["a"] * 4, "stimulus": list("wxyz"), "char_id": ["A_Uppercase"] * 4,
    ...                   "source": ["human", "human", "robot", "robot"], "answer": [1, 1, 0, 1]})
    >>> row = signal_detection(d).iloc[0]
    >>> [round(float(row[c]), 4) for c in ("hit_rate", "false_alarm_rate", "d_prime")]
    [0.8333, 0.5, 0.9674]
    """
    data = check_answers(answers)
    rows = []
    for rater, group in data.groupby("rater", observed=True, sort=True):
        human, robot = group[group["source"] == "human"], group[group["source"] == "robot"]
        if not len(human) or not len(robot):
            raise ModelError(f"rater {rater!r} answered {counted(len(human), 'human drawing')} and "
                             f"{counted(len(robot), 'robot drawing')}: d' needs both")
        hit_rate = (human["answer"].sum() + 0.5) / (len(human) + 1)
        false_alarm_rate = (robot["answer"].sum() + 0.5) / (len(robot) + 1)
        zh, zf = special.ndtri(hit_rate), special.ndtri(false_alarm_rate)
        rows.append({"rater": rater, "n_human": len(human), "n_robot": len(robot), "hits": int(human["answer"].sum()),
                     "false_alarms": int(robot["answer"].sum()), "hit_rate": hit_rate,
                     "false_alarm_rate": false_alarm_rate, "d_prime": zh - zf, "criterion": -(zh + zf) / 2})
    return pd.DataFrame(rows)


@dataclass(frozen=True, repr=False)
class ForcedChoiceResult(Result):
    """:func:`analyse_forced_choice`'s result: ``shares`` (per character and source), ``raters`` (signal
    detection per rater), ``model`` (the glmer fit) and the robot drawings' odds ratio of being judged
    human (``odds_ratio``, ``ci_low``, ``ci_high``, ``p``)."""

    shares: pd.DataFrame
    raters: pd.DataFrame
    model: GeneralizedLinearMixedFit
    odds_ratio: float
    ci_low: float
    ci_high: float
    p: float
    simulated: bool = False

    def display(self) -> str:
        by_source = self.shares.groupby("source")[["judged_human", "n"]].sum()
        share = by_source["judged_human"] / by_source["n"]
        lines = ["SIMULATED DATA"] if self.simulated else []
        lines += [f"Forced choice: {counted(int(by_source['n'].sum()), 'answer')} of "
                  f"{counted(len(self.raters), 'rater')}",
                  f"judged human: human drawings {share.get('human', np.nan):.1%}, robot drawings "
                  f"{share.get('robot', np.nan):.1%}",
                  f"{FORMULA} (binomial, logit): odds ratio robot / human {self.odds_ratio:.3f} "
                  f"[{self.ci_low:.3f}, {self.ci_high:.3f}], p = {self.p:.3g}",
                  f"d' (log-linear correction): mean {self.raters['d_prime'].mean():.3f}, SD "
                  f"{self.raters['d_prime'].std(ddof=1):.3f}; criterion mean {self.raters['criterion'].mean():.3f}"]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return json_ready({"odds_ratio": self.odds_ratio, "ci_low": self.ci_low, "ci_high": self.ci_high,
                           "p": self.p, "model": self.model.to_dict(),
                           "d_prime_mean": float(self.raters["d_prime"].mean()),
                           "criterion_mean": float(self.raters["criterion"].mean()), "simulated": self.simulated})


def analyse_forced_choice(answers: pd.DataFrame) -> ForcedChoiceResult:
    """Shares judged human, the glmer of the source and per-rater d' of a forced-choice cohort.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> rows = [(f"r{r}", f"{s}{k}", "A_Uppercase", s, int(rng.random() < (0.7 if s == "human" else 0.5)))
    ...         for r in range(30) for s in ("human", "robot") for k in range(10)]
    >>> d = pd.DataFrame(rows, columns=["rater", "stimulus", "char_id", "source", "answer"])
    >>> result = analyse_forced_choice(d)
    >>> bool(result.odds_ratio < 1), result.model.fixed.index.tolist()
    (True, ['(Intercept)', 'sourcerobot'])
    """
    data = check_answers(answers)
    if data["source"].nunique() < 2:
        raise ModelError("every drawing has the same source: the forced-choice model compares human and robot ones")
    fit = glmer(FORMULA, data, family="binomial")
    row = fit.fixed.loc["sourcerobot"]
    return ForcedChoiceResult(judged_human_shares(data), signal_detection(data), fit, float(np.exp(row.estimate)),
                              float(np.exp(row.ci_low)), float(np.exp(row.ci_high)), float(row.p),
                              provenance_of(answers).simulated)


def link_judged_human(answers: pd.DataFrame, features: pd.DataFrame,
                      names: tuple[str, ...] | list[str] | None = None) -> pd.DataFrame:
    """Per trajectory feature: how a robot drawing's odds of being judged human change per SD of the
    feature across characters (glmer), with the Spearman correlation of the characters' shares judged
    human with it (module docstring).  ``features`` has one row per character (``char_id``) and the
    feature columns (:func:`hlstudy.trajectory_features` of the generated trajectories); ``names``
    defaults to the movement features it holds.  Columns: ``feature``, ``n_characters``,
    ``estimate`` (log odds per SD), ``se``, ``ci_low``, ``ci_high``, ``odds_ratio``, ``p``, ``p_fdr``,
    ``spearman_rho``, ``spearman_p``.

    Examples
    --------
    >>> from hlstudy.characters import CHAR_IDS
    >>> rng = np.random.default_rng(2)
    >>> smooth = pd.Series(rng.normal(0, 1, 52), index=CHAR_IDS)
    >>> rows = [(f"r{r}", f"robot-{c}", c, "robot", int(rng.random() < special.expit(smooth[c])))
    ...         for r in range(20) for c in CHAR_IDS]
    >>> answers = pd.DataFrame(rows, columns=["rater", "stimulus", "char_id", "source", "answer"])
    >>> table = link_judged_human(answers, pd.DataFrame({"char_id": CHAR_IDS, "ldlj": smooth.to_numpy()}))
    >>> table[["feature", "n_characters"]].values.tolist(), bool(table["estimate"].iloc[0] > 0)
    ([['ldlj', 52]], True)
    """
    from scipy import stats
    from statsmodels.stats.multitest import multipletests

    from hlstudy.kinematics.features import MOVEMENT_FEATURES

    data = check_answers(answers)
    robot = data[data["source"] == "robot"]
    if robot.empty:
        raise ModelError("no answers to robot drawings: the link is of the generated trajectories' features")
    if "char_id" not in features.columns:
        raise ModelError("the features need a char_id column (one row per character)")
    per_char = features.drop_duplicates("char_id").set_index("char_id")
    names = [n for n in (names or MOVEMENT_FEATURES) if n in per_char.columns]
    if not names:
        raise ModelError("none of the features to link is a column of the features frame")
    shares = robot.groupby("char_id", observed=True)["answer"].mean()
    rows = []
    for name in names:
        values = pd.to_numeric(per_char[name], errors="coerce")
        known = values.dropna()
        known = known[known.index.isin(robot["char_id"].unique())]
        if len(known) < 3 or known.std(ddof=1) == 0:
            continue
        z = (known - known.mean()) / known.std(ddof=1)
        part = robot[robot["char_id"].isin(z.index)]
        part = part.assign(feature_z=part["char_id"].map(z).astype(float))
        fit = glmer("answer ~ feature_z + (1 | rater) + (1 | stimulus)", part, family="binomial")
        row = fit.fixed.loc["feature_z"]
        rho, rho_p = stats.spearmanr(known.to_numpy(), shares.reindex(known.index).to_numpy())
        rows.append({"feature": name, "n_characters": int(len(known)), "estimate": row.estimate, "se": row.se,
                     "ci_low": row.ci_low, "ci_high": row.ci_high, "odds_ratio": float(np.exp(row.estimate)),
                     "p": row.p, "spearman_rho": float(rho), "spearman_p": float(rho_p)})
    table = pd.DataFrame(rows)
    if len(table):
        ok = table["p"].notna()
        table["p_fdr"] = np.nan
        table.loc[ok, "p_fdr"] = multipletests(table.loc[ok, "p"], method="fdr_bh")[1]
    return table
