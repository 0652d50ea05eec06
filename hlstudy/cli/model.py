"""``hlstudy model``, ``hlstudy likert`` and ``hlstudy power``: the models of the ratings and
the questionnaire, and the power of the next cohort."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from hlstudy.cli.options import (
    add_cohort_options,
    add_dataset_option,
    add_output_options,
    dataset,
    input_path,
    name_list,
    non_empty,
    non_negative_int,
    output_path,
    points,
    positive_int,
    print_json,
    print_tables,
    print_written,
    probability,
    rater_counts,
    requested_folder,
    seed_int,
    study,
)
from hlstudy.cli.registry import Commands
from hlstudy.errors import HlstudyError
from hlstudy.paths import ProjectPaths

if TYPE_CHECKING:
    pass

#: The commands of this module and their one-line help (read by :mod:`hlstudy.cli.registry`).
COMMANDS = {
    "model": "mixed model of the ratings (score ~ case + (1|rater) + (1|character), or any lme4 --formula), "
             "REML, Satterthwaite df",
    "likert": "cumulative link mixed model of the Likert items, answer ~ item + (1|rater), or any clmm --formula "
              "(ordinal::clmm)",
    "power": "simulation-based power of the next cohort from the fitted crossed model",
}


#: The families ``--formula`` fits with lme4's glmer (:func:`hlstudy.glmer`).
GLMER_FAMILIES = ("binomial", "poisson")


def add_model(c: Commands) -> None:
    from hlstudy.analyses.rating_model import BOOTSTRAP_LRT_SEED
    from hlstudy.models.fitted import FAMILIES

    p = c.add("model", model, "hlstudy model --covariates features.csv --terms ldlj --json")
    add_cohort_options(p)
    add_output_options(p)
    p.add_argument("--covariates", metavar="FILE", type=input_path,
                   help="CSV of per-character covariates (a character column)")
    p.add_argument("--terms", metavar="NAME[,NAME]", type=name_list, help="covariate columns to add as fixed effects")
    p.add_argument("--interaction", action="store_true", help="add case:cohort")
    p.add_argument("--char-by-cohort", action=argparse.BooleanOptionalAction, default=None,
                   help="add (1 | character:cohort) (default: whenever cohort or case:cohort is tested, i.e. "
                        "with several cohorts)")
    p.add_argument("--family", choices=(*FAMILIES, *GLMER_FAMILIES), default="gaussian",
                   help="gaussian (default: REML, Satterthwaite) or ordbeta (ordered beta model of the bounded "
                        "slider, its piles at 0 and 100; effects also in points); with --formula also binomial or "
                        "poisson (lme4's glmer)")
    p.add_argument("--sensitivity", action="store_true",
                   help="also the sensitivity analyses the report has: the logit-scale model, the ordered beta model "
                        "(scores within 0-100), their comparison in points, and the raters' ICC (default: the one "
                        "model asked for)")
    p.add_argument("--bootstrap", type=non_negative_int, default=0, metavar="N",
                   help="parametric-bootstrap LRT with N draws")
    p.add_argument("--seed", type=seed_int, default=BOOTSTRAP_LRT_SEED,
                   help=f"bootstrap seed (default {BOOTSTRAP_LRT_SEED})")
    own = p.add_argument_group("a model of your own (lme4's formula language)")
    own.add_argument("--formula", type=non_empty, metavar="FORMULA",
                     help="e.g. \"score ~ case + (1 + case | rater) + (1 | character)\"; on the cohorts the columns "
                          "are score, case, cohort, rater (unique across cohorts), character, letter, trial and "
                          "any --covariates")
    own.add_argument("--data", metavar="FILE", type=input_path,
                     help="fit --formula to this CSV/TSV/xlsx instead of the cohorts, read as cohort add reads it "
                          "(delimiter, decimal comma, encoding; empty cells and NA are missing)")
    add_data_limits(own)
    own.add_argument("--bounds", type=score_bounds, default=None, metavar="LO,HI",
                     help="--family ordbeta: the scale's ends (default 0,100); 0,1 for proportions")
    own.add_argument("--link", choices=("logit", "probit", "cloglog", "log"), default=None,
                     help="--family binomial: logit (default), probit or cloglog; poisson: log")
    own.add_argument("--nagq", type=positive_int, default=1, metavar="N",
                     help="--family binomial/poisson: adaptive Gauss-Hermite nodes (default 1, the Laplace "
                          "approximation; more needs one random intercept term, as lme4)")
    own.add_argument("--weights", metavar="COLUMN", type=non_empty,
                     help="--family binomial: the column of trials when the response is a proportion (lme4's "
                          "weights)")
    own.add_argument("--ddf", type=ddf_name, default="satterthwaite",
                     help="df of the t and F tests: Satterthwaite (default, lmerTest's) or Kenward-Roger (pbkrtest's "
                          "adjusted SEs; REML, at most 5,000 observations)")
    method = own.add_mutually_exclusive_group()
    method.add_argument("--reml", dest="reml", action="store_true", default=True, help="REML (default)")
    method.add_argument("--ml", dest="reml", action="store_false", help="maximum likelihood")


def add_data_limits(group) -> None:
    """How a ``--data`` file is read: ``--sheet``, ``--factor``, ``--levels``, and how much of it
    (``--max-mb``, ``--max-columns``) before it is refused."""
    group.add_argument("--sheet", metavar="NAME", type=non_empty,
                       help="--data FILE.xlsx: the sheet to read (default: the first)")
    group.add_argument("--factor", metavar="COL[,COL]", type=name_list,
                       help="--data: columns of numbers that are groups, not quantities (R's factor(x))")
    group.add_argument("--levels", metavar="COL=a,b,c", type=column_levels, action="append", default=[],
                       help="--data: a factor's levels in this order, the first the reference (R's factor(x, levels "
                            "= c(...))); repeat for several columns")
    group.add_argument("--max-mb", type=positive_int, default=256, metavar="MB",
                       help="--data: the largest file read (default 256 MB)")
    group.add_argument("--max-columns", type=positive_int, default=10_000, metavar="N",
                       help="--data: the most columns its header may have (default 10,000)")


def column_levels(text: str) -> tuple[str, list[str]]:
    """``--levels COL=a,b,c`` as ``(column, levels)``."""
    column, sep, rest = text.partition("=")
    levels = [v.strip() for v in rest.split(",") if v.strip()]
    if not sep or not column.strip() or len(levels) < 2:
        raise argparse.ArgumentTypeError(f"{text!r}: write COL=level1,level2[,...] (at least two levels)")
    return column.strip(), levels


def ddf_name(text: str) -> str:
    """``--ddf`` in any spelling R uses (Satterthwaite, Kenward-Roger, KR)."""
    from hlstudy.models.design import ModelError
    from hlstudy.models.inference.ddf import ddf_method

    try:
        return ddf_method(text)
    except ModelError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def score_bounds(text: str) -> tuple[float, float]:
    """argparse type: ``LO,HI``, two finite numbers with LO < HI."""
    parts = [p.strip() for p in text.split(",")]
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: two numbers, LO,HI (e.g. 0,100)") from None
    if not (lo < hi) or not all(map(lambda v: abs(v) < float("inf"), (lo, hi))):
        raise argparse.ArgumentTypeError(f"{text!r}: LO must be below HI, both finite")
    return lo, hi


def own_data(args: argparse.Namespace, paths: ProjectPaths, cohort_data) -> tuple:
    """A ``--formula``'s data: ``--data FILE`` (its name redacted where it names a person) or the
    cohorts' frame ``cohort_data(chosen)`` builds, and the source to name in captions."""
    from pathlib import Path

    if not args.data and (args.sheet is not None or args.factor is not None or args.levels):
        raise HlstudyError("--sheet, --factor and --levels apply to a --data file")
    if args.data:
        if args.cohort or getattr(args, "covariates", None):
            raise HlstudyError("--data fits a table of your own: leave out --cohort and --covariates")
        import sys

        from hlstudy.cohorts.formats.text import ReadLimits
        from hlstudy.cohorts.personal import redact_name
        from hlstudy.data.model_data import read_model_data, set_factors

        limits = ReadLimits(max_bytes=args.max_mb * 2**20, max_columns=args.max_columns)
        data = read_model_data(args.data, limits, sheet=args.sheet)
        # a file named after a person (an export named by a participant's e-mail) is not written out
        name = redact_name(Path(args.data).name)
        factors = [c.strip() for c in args.factor.split(",") if c.strip()] if args.factor else []
        data = set_factors(data, factors, dict(args.levels), name)
        data.attrs["read_line"] = f"{name}: {data.attrs['read_as']}, {len(data)} rows"
        refuse_personal_levels(data, args.formula, name)
        for note in data.attrs.get("notes", []):
            print(f"note: {name}: {note}", file=sys.stderr)
        return data, name
    chosen = study(args, paths)
    return cohort_data(chosen), ", ".join(chosen.cohorts)


def say_how_read(data) -> None:
    """One line on stderr, after the fit: how a ``--data`` file was read (delimiter, decimal mark,
    encoding or sheet) and its rows."""
    import sys

    if "read_line" in data.attrs:
        print(data.attrs["read_line"], file=sys.stderr)


def refuse_personal_levels(data, formula: str, name: str) -> None:
    """A text column the formula uses whose values look like personal data (e-mail addresses,
    names, phone numbers) is refused: its levels would be printed and written as coefficient
    and group names."""
    import pandas as pd

    from hlstudy.cohorts.personal import scan_values
    from hlstudy.models.formula import parse_formula
    from hlstudy.models.glmer import readable_formula

    for column in parse_formula(readable_formula(formula)).variables:
        if column in data.columns and not pd.api.types.is_numeric_dtype(data[column]):
            for finding in scan_values(name, column, data[column].dropna().astype(str)):
                raise HlstudyError(f"{finding.describe()}: the model would print and write them as coefficient or "
                                   "group names; replace them with codes first (e.g. R001, R002, ...: `hlstudy "
                                   "cohort add --drop-personal` does it for rating exports)")


def report_formula_model(args: argparse.Namespace, paths: ProjectPaths, product) -> None:
    """Notes on stderr; the JSON, or the summary and the tables, on stdout; tables under --out."""
    import sys

    from hlstudy.tables import write_tables

    folder = requested_folder(args, paths)
    if args.json:   # the text's summary carries the notes; beside JSON they go to stderr, once
        for note in product.result.notes():
            print(f"note: {note}", file=sys.stderr)
        print_json(product.json)
    else:
        print(product.result.summary())
        print()
        print_tables(product.tables, shown=product.result.notes())
    if folder is not None:
        print_written(write_tables(product.tables, folder))


def formula_model(args: argparse.Namespace, paths: ProjectPaths) -> int:
    """``model --formula``: the user's lme4 formula on the cohorts or on ``--data FILE``."""
    import sys

    from hlstudy.products.formula_model import formula_model as fit_formula
    from hlstudy.products.formula_model import ordbeta_formula_model
    from hlstudy.tables import write_tables

    clashes = [flag for flag, used in (("--terms", args.terms), ("--interaction", args.interaction),
                                       ("--char-by-cohort", args.char_by_cohort is not None),
                                       ("--bootstrap", args.bootstrap), ("--sensitivity", args.sensitivity)) if used]
    if args.family != "gaussian":
        clashes += [flag for flag, used in (("--ddf", args.ddf != "satterthwaite"), ("--ml", not args.reml))
                    if used]
    if args.family != "ordbeta" and args.bounds is not None:
        clashes.append("--bounds (an option of --family ordbeta)")
    if args.family not in GLMER_FAMILIES:
        clashes += [f"{flag} (an option of --family binomial or poisson)" for flag, used in
                    (("--link", args.link), ("--nagq", args.nagq != 1), ("--weights", args.weights)) if used]
    if clashes:
        raise HlstudyError(f"--formula says the whole model: leave out {', '.join(clashes)}")

    def cohort_data(chosen):
        from hlstudy.cohorts.study import model_data
        from hlstudy.data.covariates import attach_covariates, read_covariates

        ratings = chosen.ratings
        if args.covariates:
            ratings = attach_covariates(ratings, read_covariates(args.covariates), source=args.covariates)
        return model_data(ratings)

    data, source = own_data(args, paths, cohort_data)
    if args.family in GLMER_FAMILIES:
        from hlstudy.products.formula_model import glmer_formula_model

        product = glmer_formula_model(data, args.formula, source=source, family=args.family, link=args.link,
                                      nagq=args.nagq, weights=args.weights)
        say_how_read(data)
        report_formula_model(args, paths, product)
        return 0
    if args.family == "ordbeta":
        product = ordbeta_formula_model(data, args.formula, source=source, bounds=args.bounds or (0.0, 100.0))
        say_how_read(data)
        report_formula_model(args, paths, product)
        return 0
    folder = requested_folder(args, paths)
    product = fit_formula(data, args.formula, reml=args.reml, source=source, ddf=args.ddf)
    say_how_read(data)
    if args.json:   # the text's summary carries the notes; beside JSON they go to stderr, once
        for note in product.result.notes():
            print(f"note: {note}", file=sys.stderr)
        print_json(product.json)
    else:
        print(product.result.summary(args.ddf))
        print()
        print(product.tables[1].full_caption)
        print(product.tables[1].display.to_string(index=False))
        r2 = product.json["r2"]
        conditional = "not defined (singular fit)" if r2["note"] else f"{r2['conditional']:.4f}"
        print(f"\nR2 (Nakagawa): marginal {r2['marginal']:.4f}, conditional {conditional}")
    if folder is not None:
        print_written(write_tables(product.tables, folder))
    return 0


def model(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.analyses.rating_model import default_terms
    from hlstudy.products.model import study_model
    from hlstudy.tables import write_tables

    if args.formula:
        return formula_model(args, paths)
    if args.data:
        raise HlstudyError("--data is the table a --formula is fitted to: pass the formula too")
    if args.sheet is not None or args.factor is not None or args.levels:
        raise HlstudyError("--sheet, --factor and --levels say how a --data file is read: pass --formula and --data")
    if args.bounds is not None:
        raise HlstudyError("--bounds is an option of a --formula model with --family ordbeta: pass the formula too")
    if args.family in GLMER_FAMILIES or args.link or args.nagq != 1 or args.weights:
        raise HlstudyError("--family binomial/poisson (and --link, --nagq, --weights) fit a --formula of your own "
                           "(lme4's glmer): pass the formula too")
    if args.ddf != "satterthwaite" or not args.reml:
        raise HlstudyError("--ddf and --ml are options of a --formula model: pass the formula too")
    if args.terms and not args.covariates:
        raise HlstudyError("--terms names covariate columns: pass them with --covariates FILE")
    folder = requested_folder(args, paths)
    ratings = study(args, paths).ratings
    if args.covariates:
        from hlstudy.data.covariates import attach_covariates, read_covariates

        ratings = attach_covariates(ratings, read_covariates(args.covariates), source=args.covariates)
    terms = default_terms(ratings, interaction=args.interaction,
                          covariates=(args.terms or "").split(",") if args.covariates else ())
    if args.sensitivity and args.family != "gaussian":
        raise HlstudyError("--sensitivity adds the logit and ordered beta models beside the Gaussian one: leave out "
                           "--family")
    product = study_model(ratings, terms, family=args.family, bootstrap=args.bootstrap, seed=args.seed,
                          char_by_cohort=args.char_by_cohort, sensitivity=args.sensitivity)
    payload, tables = product.json, list(product.tables)
    if args.sensitivity and product.result.logit_model is not None:  # None: scores outside 0-100 (said in notes)
        from hlstudy.products.model import bounded_sensitivity

        ordbeta, comparison, bounded_tables = bounded_sensitivity(ratings, product)
        payload = {**payload, "ordered_beta": ordbeta.to_dict(), "comparison": comparison.to_dict(orient="records")}
        tables += bounded_tables
    if args.json:
        print_json(payload)
        return 0
    if folder is None:
        print_tables(tables)
        return 0
    print_written(write_tables(tables, folder))
    return 0


def add_likert(c: Commands) -> None:
    from hlstudy.models.clmm import LINKS, THRESHOLDS

    p = c.add("likert", likert, "hlstudy likert --table III --json")
    add_cohort_options(p)
    p.add_argument("--table", choices=("III", "IV", "all"), default=None,
                   help="Table III's items (influencing factors), Table IV's (collaboration) or all (default)")
    p.add_argument("--nagq", type=positive_int, default=1, metavar="N",
                   help="1: Laplace approximation (default, clmm's); N > 1: adaptive Gauss-Hermite with N nodes")
    own = p.add_argument_group("a model of your own (ordinal::clmm's formula language)")
    own.add_argument("--formula", type=non_empty, metavar="FORMULA",
                     help="e.g. \"answer ~ item + (1 | rater)\"; on the cohorts the columns are answer (1-5), item "
                          "(codebook order; the first is the reference), table, cohort and rater (unique across "
                          "cohorts)")
    own.add_argument("--data", metavar="FILE", type=input_path,
                     help="fit --formula to this CSV/TSV/xlsx instead of the cohorts' answers")
    add_data_limits(own)
    own.add_argument("--link", choices=LINKS, default="logit", help="the cumulative link (default logit)")
    own.add_argument("--threshold", choices=THRESHOLDS, default="flexible",
                     help="the thresholds' structure (default flexible)")
    p.add_argument("--out", metavar="DIR", type=output_path,
                   help="with --formula: also write the tables (CSV, Markdown, LaTeX) to DIR")
    p.add_argument("--overwrite", action="store_true", help="replace files already in --out")


def likert(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.analyses.describe import MODEL_TABLES, questionnaire_model

    if args.formula:
        from hlstudy.products.formula_model import clmm_formula_model

        if args.data and args.table:
            raise HlstudyError("--table chooses among the cohorts' items: leave it out with --data")

        def cohort_data(chosen):
            if not len(chosen.likert):
                raise HlstudyError(f"no questionnaire answers in {', '.join(chosen.cohorts)}: nothing to model")
            from hlstudy.analyses.describe import MODEL_TABLES
            from hlstudy.cohorts.study import likert_answers

            return likert_answers(chosen, MODEL_TABLES[args.table] if args.table else None)

        data, source = own_data(args, paths, cohort_data)
        product = clmm_formula_model(data, args.formula, source=source, link=args.link, threshold=args.threshold,
                                     nagq=args.nagq)
        say_how_read(data)
        report_formula_model(args, paths, product)
        return 0
    for flag, used in (("--data", args.data), ("--out", args.out), ("--link", args.link != "logit"),
                       ("--threshold", args.threshold != "flexible"), ("--sheet", args.sheet is not None),
                       ("--factor", args.factor is not None), ("--levels", bool(args.levels))):
        if used:
            raise HlstudyError(f"{flag} is an option of a --formula model: pass the formula too")
    chosen = study(args, paths)
    answers = chosen.likert
    if not len(answers):
        raise HlstudyError(f"no questionnaire answers in {', '.join(chosen.cohorts)}: nothing to model")
    table_name = args.table or "all"
    table = MODEL_TABLES[table_name]
    if table is not None and not (answers["table"] == table).any():
        raise HlstudyError(f"no answers to the items of Table {table_name} in {', '.join(chosen.cohorts)}")
    fitted = questionnaire_model(answers, table_name, chosen.codebook or None, nagq=args.nagq)
    if args.json:
        from hlstudy.analyses.likert import likert_summary

        print_json({"table": table_name, **likert_summary(fitted)})
    else:
        print(fitted.summary())
    return 0


def add_power(c: Commands) -> None:
    from hlstudy.analyses.power import ALPHA, DEFAULT_CASE_DIFFERENCE, DEFAULT_RATERS, N_SIMS, POWER_SEED

    p = c.add("power", power, "hlstudy power --raters 10,21,42 --case-diff 3 --sims 500")
    add_cohort_options(p)
    add_output_options(p)
    add_dataset_option(p)
    raters = ",".join(str(n) for n in DEFAULT_RATERS)
    p.add_argument("--raters", type=rater_counts, default=raters, help=f"rater counts to plan for (default {raters})")
    effect = p.add_mutually_exclusive_group()
    effect.add_argument("--case-diff", type=points, default=DEFAULT_CASE_DIFFERENCE, metavar="POINTS",
                        help=f"uppercase - lowercase difference to detect (default {DEFAULT_CASE_DIFFERENCE:g} points)")
    effect.add_argument("--feature-effect", type=points, metavar="POINTS",
                        help="per-SD effect of a character feature to detect (points)")
    p.add_argument("--feature", type=non_empty, metavar="NAME",
                   help="feature whose values the effect multiplies (default: a seeded normal covariate)")
    p.add_argument("--sims", type=positive_int, default=N_SIMS,
                   help=f"simulated cohorts per rater count (default {N_SIMS})")
    p.add_argument("--alpha", type=probability, default=ALPHA, help=f"significance level (default {ALPHA:g})")
    p.add_argument("--seed", type=seed_int, default=POWER_SEED, help=f"random seed (default {POWER_SEED})")


def power(args: argparse.Namespace, paths: ProjectPaths) -> int:
    import sys

    from hlstudy.analyses.power import power_analysis
    from hlstudy.data import load_generated
    from hlstudy.kinematics.features import FEATURE_DICTIONARY
    from hlstudy.products.power import feature_covariate, power_tables, write_power

    if args.feature and args.feature_effect is None:
        raise HlstudyError("--feature names the feature whose effect --feature-effect POINTS sets: pass both")
    if args.feature and args.feature not in FEATURE_DICTIONARY:
        raise HlstudyError(f"unknown feature {args.feature!r}; see features_dictionary.csv")
    kind, effect = ("feature", args.feature_effect) if args.feature_effect is not None else ("case", args.case_diff)
    state = dataset(args, paths) if kind == "feature" else None
    folder = requested_folder(args, paths, state)
    ratings = study(args, paths).ratings
    covariate = feature_covariate(load_generated(paths.generated), args.feature) if args.feature else None
    result = power_analysis(ratings, n_raters=args.raters, effect=effect, kind=kind, covariate=covariate,
                            feature=args.feature, n_sims=args.sims, alpha=args.alpha, seed=args.seed,
                            progress=sys.stderr.isatty())
    if args.json:
        print_json(result.to_dict(), state)
        return 0
    if folder is None:
        print_tables(power_tables(result.table, result.components, result.effect, result.kind, result.alpha,
                                  result.seed, result.simulated))
        return 0
    print_written(write_power(result, folder))
    return 0


PARSERS = {"model": add_model, "likert": add_likert, "power": add_power}
