# Reference values for tests/test_models.py (character within cohort): lme4 + lmerTest
# (Debian's r-cran-lme4, r-cran-lmertest) on tests/R/data_two_cohorts.csv (written by
# make_bounded_data.py). Run from the repository root:  Rscript tests/R/char_by_cohort.R
# -> tests/R/char_by_cohort.json. R is never needed by the package or CI.
suppressPackageStartupMessages({library(lme4); library(lmerTest); library(jsonlite)})
d <- read.csv("tests/R/data_two_cohorts.csv")
d$case <- factor(d$case, levels = c("Lowercase", "Uppercase"))
d$cohort <- factor(d$cohort)
fit_one <- function(formula) {
  m <- lmerTest::lmer(as.formula(formula), data = d, REML = TRUE, control = lmerControl(optimizer = "bobyqa"))
  s <- summary(m, ddf = "Satterthwaite")$coefficients
  vc <- as.data.frame(VarCorr(m))
  fixed <- lapply(seq_len(nrow(s)), function(i) list(estimate = s[i, "Estimate"], se = s[i, "Std. Error"],
                                                     df = s[i, "df"], p = s[i, "Pr(>|t|)"]))
  names(fixed) <- rownames(s)
  variance <- as.list(setNames(vc$vcov, vc$grp))
  list(formula = formula, fixed = fixed, variance = variance, reml_criterion = unname(REMLcrit(m)))
}
out <- list(
  software = list(R = R.version.string, lme4 = as.character(packageVersion("lme4")),
                  lmerTest = as.character(packageVersion("lmerTest"))),
  with = fit_one("score ~ case + cohort + case:cohort + (1 | rater) + (1 | character) + (1 | character:cohort)"),
  without = fit_one("score ~ case + cohort + case:cohort + (1 | rater) + (1 | character)")
)
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE), "tests/R/char_by_cohort.json")
