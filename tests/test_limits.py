"""Every input bounded, every test following terms (issue 38, parts 3 and 4).

Tried on main at 1f31052: ``score ~ case^30`` ran ~50 s into a MemoryError, a 12-way
interaction and a 1,000-level fixed factor ran for minutes, the random part, the emmeans grid
and ``--nagq`` had no bound; ``--data /dev/zero`` read until memory ran out, a FIFO hung, a
1,000,000-column header hung, an xlsx with one cell at XFD1048576 padded itself into a
MemoryError; ``score ~ score`` fitted the response on itself, two factors whose columns share a
name lost one F test, a back-quoted ``a:b`` merged with the interaction, ``score ~ 0 + (1|g)``
and as many columns as rows were internal errors.  Each is a one-line refusal now (naming
the limit and how to raise it) or a fit R makes.
"""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hlstudy as hl
from hlstudy.characters import CHAR_IDS
from hlstudy.cli import main
from hlstudy.models.design import ModelError

SHIPPED = Path(os.environ["HLSTUDY_ROOT"])
REPO = Path(__file__).resolve().parents[1]


def _ratings(n_raters: int = 21, seed: int = 5) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    chars = list(CHAR_IDS)
    frame = pd.DataFrame({"rater": np.repeat([f"R{k:02d}" for k in range(n_raters)], len(chars)),
                          "character": chars * n_raters})
    frame["case"] = frame["character"].str.split("_").str[1]
    frame["score"] = (60 + 8 * (frame["case"] == "Uppercase") + rng.normal(0, 15, len(frame))
                      + np.repeat(rng.normal(0, 8, n_raters), len(chars))).round(1)
    for name in "abcdefghijkl":
        frame[name] = rng.choice(["u", "v"], len(frame))
    return frame


def _model(tmp_path: Path, formula: str, frame: pd.DataFrame | None = None, *extra: str) -> tuple[int, str, str]:
    path = tmp_path / "data.csv"
    (frame if frame is not None else _ratings()).to_csv(path, index=False)
    return _run(["model", "--formula", formula, "--data", str(path), "--json", *extra])


def _run(argv: list[str]) -> tuple[int, str, str]:
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["--root", str(SHIPPED), *argv])
    return code, out.getvalue(), err.getvalue()


def _refused(result: tuple[int, str, str], *words: str) -> str:
    code, _, err = result
    assert code == 2, err
    assert err.count("\n") == 1 and "internal error" not in err and "Traceback" not in err, err
    for word in words:
        assert word in err, err
    return err


# ------------------------------------------------------------------ model limits, before any work
def test_a_power_of_one_term_is_the_term_and_takes_no_time(tmp_path):
    started = time.perf_counter()
    code, out, err = _model(tmp_path, "score ~ case^30 + (1 | rater)")
    assert code == 0, err
    assert list(json.loads(out)["fixed"]) == ["(Intercept)", "caseUppercase"]
    assert time.perf_counter() - started < 20  # was 50 s, then MemoryError


def test_a_twelve_way_interaction_is_refused_at_once_naming_the_limit(tmp_path, monkeypatch):
    started = time.perf_counter()
    _refused(_model(tmp_path, "score ~ a*b*c*d*e*f*g*h*i*j*k*l + (1 | rater)"),
             "fixed-effect terms, over the limit of 256", "HLSTUDY_MAX_TERMS")
    assert time.perf_counter() - started < 5
    monkeypatch.setenv("HLSTUDY_MAX_TERMS", "4")
    _refused(_model(tmp_path, "score ~ a*b*c + (1 | rater)"), "over the limit of 4")


def test_a_factor_with_thousands_of_levels_among_the_fixed_effects_is_refused(tmp_path):
    frame = _ratings()
    frame["stimulus"] = [f"s{k % 1050}" for k in range(len(frame))]
    started = time.perf_counter()
    _refused(_model(tmp_path, "score ~ stimulus + (1 | rater)", frame),
             "'stimulus' has 1,050 levels of a factor among the fixed effects, over the limit of 1,000")
    assert time.perf_counter() - started < 10  # was past 120 s


def test_a_factor_over_the_level_limit_is_refused_with_the_random_effect_it_should_be(tmp_path, monkeypatch):
    monkeypatch.setenv("HLSTUDY_MAX_FACTOR_LEVELS", "40")
    _refused(_model(tmp_path, "score ~ character + (1 | rater)"), "the fixed-effect factor 'character' has 52",
             "(1 | character)", "HLSTUDY_MAX_FACTOR_LEVELS")


def test_a_random_term_with_hundreds_of_parameters_is_refused(tmp_path):
    _refused(_model(tmp_path, "score ~ a + (a*b*c*d*e | rater)"), "528 random-effect variance and covariance",
             "(expr || g)", "HLSTUDY_MAX_RANDOM_PARAMETERS")


def test_a_reference_grid_of_a_million_rows_is_refused():
    frame = _ratings()
    for k in range(20):
        frame[f"f{k}"] = np.random.default_rng(k).choice(["x", "y"], len(frame))
    fit = hl.lmer("score ~ " + " + ".join(f"f{k}" for k in range(20)) + " + (1 | rater)", frame)
    with pytest.raises(ModelError, match=r"has 1,048,576 rows of the reference grid, over the limit of 100,000"):
        hl.emmeans(fit, "f0")
    assert len(hl.emmeans(fit, "f0", at={f"f{k}": "x" for k in range(1, 20)}).means) == 2


@pytest.mark.parametrize("nagq, words", [(1_000_000, ("beyond 300", "underflow")), (101, ("over the limit of 100",
                                                                                        "HLSTUDY_MAX_NAGQ"))])
def test_nagq_is_bounded_before_any_work(nagq, words):
    started = time.perf_counter()
    _refused(_run(["likert", "--nagq", str(nagq), "--formula", "score ~ item + (1 | rater)"]), *words)
    assert time.perf_counter() - started < 5


def test_a_limit_set_to_something_that_is_not_a_number_is_a_user_error(tmp_path, monkeypatch):
    monkeypatch.setenv("HLSTUDY_MAX_TERMS", "lots")
    _refused(_model(tmp_path, "score ~ a*b + (1 | rater)"), "HLSTUDY_MAX_TERMS='lots' is not a whole number")


# ------------------------------------------------------------------ tests follow terms
def test_the_response_on_the_right_is_dropped_with_a_note_as_r_drops_it(tmp_path):
    code, out, err = _model(tmp_path, "score ~ score + case + (1 | rater)")
    assert code == 0 and "the response score appeared on the right-hand side and was dropped" in err
    fixed = json.loads(out)["fixed"]
    assert list(fixed) == ["(Intercept)", "caseUppercase"] and abs(fixed["caseUppercase"]["t"]) < 100


def test_factors_whose_columns_share_a_name_keep_their_own_tests():
    rng = np.random.default_rng(8)
    frame = pd.DataFrame({"score": rng.normal(size=60), "g": np.repeat(range(12), 5),
                          "a": rng.choice(["a", "bc"], 60), "ab": rng.choice(["a", "c"], 60)})
    fit = hl.lmer("score ~ a + ab + (1 | g)", frame)
    assert fit.fixed.index.tolist() == ["(Intercept)", "abc", "abc"]  # R names both so
    renamed = frame.assign(ab=frame["ab"].map({"a": "a", "c": "z"}))
    plain = hl.lmer("score ~ a + ab + (1 | g)", renamed)
    table, reference = hl.anova(fit).table, hl.anova(plain).table
    assert table.index.tolist() == ["a", "ab"] and table["num_df"].tolist() == [1, 1]
    np.testing.assert_allclose(table["F"], reference["F"], rtol=1e-10)
    means = hl.emmeans(fit, "a").means
    np.testing.assert_allclose(means["emmean"], hl.emmeans(plain, "a").means["emmean"], rtol=1e-10)
    assert means["emmean"].nunique() == 2


def test_a_back_quoted_column_that_looks_like_an_interaction_is_its_own_term():
    rng = np.random.default_rng(9)
    frame = pd.DataFrame({"score": rng.normal(size=60), "g": np.repeat(range(12), 5), "a": rng.normal(size=60),
                          "b": rng.normal(size=60), "a:b": rng.normal(size=60)})
    fit = hl.lmer("score ~ a*b + `a:b` + (1 | g)", frame)
    assert fit.fixed.index.tolist() == ["(Intercept)", "a", "b", "`a:b`", "a:b"]  # R's names
    assert hl.anova(fit).table.index.tolist() == ["a", "b", "`a:b`", "a:b"]
    np.testing.assert_allclose(fit.fixed.loc["`a:b`", "estimate"],
                               hl.lmer("score ~ a*b + ab + (1 | g)", frame.rename(columns={"a:b": "ab"}))
                               .fixed.loc["ab", "estimate"], rtol=1e-10)


def test_a_model_without_fixed_effects_fits_as_lme4_fits_it():
    """``lmer(score ~ 0 + (1 | rater), d)`` in lme4 1.1: theta 2.528210810515 (to its optimiser's
    precision); the exact optimum is within 1e-7 of it."""
    rng = np.random.default_rng(1)
    frame = pd.DataFrame({"score": rng.normal(50, 20, 200), "rater": np.repeat([f"r{i}" for i in range(20)], 10)})
    fit = hl.lmer("score ~ 0 + (1 | rater)", frame)
    assert fit.fixed.empty and fit.theta[0] == pytest.approx(2.528210810515, rel=1e-7)
    assert hl.anova(fit).table.empty


def test_as_many_fixed_effects_as_observations_is_a_user_error(tmp_path):
    frame = pd.DataFrame({"score": np.arange(12.0), "rater": np.repeat(["a", "b", "c", "d"], 3),
                          "level": [f"l{k}" for k in range(12)]})
    _refused(_model(tmp_path, "score ~ level + (1 | rater)", frame), "12 estimable fixed effects for 12 observation")


# ------------------------------------------------------------------ --data and exports
def test_data_from_a_device_is_refused_before_it_is_read(tmp_path):
    _refused(_run(["model", "--formula", "score ~ case + (1 | rater)", "--data", "/dev/zero"]),
             "/dev/zero: is a device, not a file of data")


def test_data_from_a_pipe_is_refused_without_waiting(tmp_path):
    fifo = tmp_path / "ratings.csv"
    os.mkfifo(fifo)
    done: list = []
    thread = threading.Thread(target=lambda: done.append(_run(["model", "--formula", "score ~ case + (1 | rater)",
                                                               "--data", str(fifo)])), daemon=True)
    thread.start()
    thread.join(timeout=20)
    if thread.is_alive():  # unblock the reader before failing
        with open(fifo, "w"):
            pass
        pytest.fail("hlstudy waited for a writer on a FIFO")
    _refused(done[0], "is a pipe, not a file of data")
    assert _refused(_run(["cohort", "add", str(fifo), "--name", "x", "--raw-min", "0", "--raw-max", "100"]),
                    "is a pipe")


def test_a_header_of_a_million_columns_is_refused_in_a_moment(tmp_path):
    path = tmp_path / "wide.csv"
    path.write_text(",".join(f"c{k}" for k in range(1_000_000)) + "\n" + ",".join("1" * 1) + "\n")
    started = time.perf_counter()
    _refused(_run(["model", "--formula", "c0 ~ c1 + (1 | c2)", "--data", str(path)]),
             "the header has 1,000,000 columns, over the limit of 10,000", "--max-columns")
    _refused(_run(["cohort", "add", str(path), "--name", "wide", "--raw-min", "0", "--raw-max", "100"]),
             "the header has 1,000,000 columns")
    assert time.perf_counter() - started < 20


def test_a_data_file_that_is_not_utf8_is_read_with_a_note_saying_where(tmp_path):
    frame = _ratings()
    frame.loc[3, "a"] = "ü"
    path = tmp_path / "data.csv"
    path.write_bytes(frame.to_csv(index=False).encode("cp1252"))
    code, out, err = _run(["model", "--formula", "score ~ case + (1 | rater)", "--data", str(path), "--json"])
    assert code == 0 and "note: data.csv: byte 0xFC on line 5 is not UTF-8: read as Windows-1252" in err
