# Reference values for tests/test_lmer.py from lme4 + lmerTest (Debian's r-cran-lme4,
# r-cran-lmertest). Run from the repository root:  Rscript tests/R/lmer.R
# Writes tests/R/lme4_data/*.csv (three of lme4's data sets) and tests/R/lmer.json.
# R is never needed by the package or CI.
suppressPackageStartupMessages({library(lme4); library(lmerTest); library(jsonlite)})
dir.create("tests/R/lme4_data", showWarnings = FALSE)
write.csv(sleepstudy, "tests/R/lme4_data/sleepstudy.csv", row.names = FALSE)
write.csv(Penicillin, "tests/R/lme4_data/Penicillin.csv", row.names = FALSE)
write.csv(Pastes[, c("strength", "batch", "cask")], "tests/R/lme4_data/Pastes.csv", row.names = FALSE)
read <- function(file) {
  d <- read.csv(file, stringsAsFactors = TRUE)
  if ("Subject" %in% names(d)) d$Subject <- factor(d$Subject)
  if ("feat" %in% names(d)) d$feat2 <- 2 * d$feat
  d
}
fit_one <- function(name, file, formula, reml, extra = FALSE) {
  d <- read(file)
  m <- lmerTest::lmer(as.formula(formula), data = d, REML = reml,
                      control = lmerControl(optimizer = "bobyqa", optCtrl = list(rhobeg = 2e-3, rhoend = 2e-10)))
  s <- summary(m, ddf = "Satterthwaite")$coefficients
  vc <- as.data.frame(VarCorr(m))
  vc[is.na(vc)] <- ""
  out <- list(name = name, file = basename(file), formula = formula, reml = reml,
              fixed = lapply(setNames(seq_len(nrow(s)), rownames(s)), function(i)
                list(estimate = s[i, "Estimate"], se = s[i, "Std. Error"], df = s[i, "df"], p = s[i, "Pr(>|t|)"])),
              varcorr = vc, theta = unname(getME(m, "theta")), sigma = sigma(m),
              criterion = if (reml) unname(REMLcrit(m)) else unname(deviance(m)),
              loglik = as.numeric(logLik(m)), aic = AIC(m), bic = BIC(m), nobs = nobs(m),
              ngroups = as.list(ngrps(m)), singular = isSingular(m))
  if (extra) {
    re <- as.data.frame(ranef(m, condVar = TRUE))
    out$ranef <- data.frame(grpvar = as.character(re$grpvar), term = as.character(re$term),
                            grp = as.character(re$grp), condval = re$condval, condsd = re$condsd)
    out$fitted_head <- unname(head(fitted(m), 10))
    nd <- head(d, 6)
    out$predict_population <- unname(predict(m, newdata = nd, re.form = NA))
    out$predict_conditional <- unname(predict(m, newdata = nd))
  }
  out
}
cases <- list(
  fit_one("sleep_slopes", "tests/R/lme4_data/sleepstudy.csv", "Reaction ~ Days + (Days | Subject)", TRUE, TRUE),
  fit_one("sleep_slopes_ml", "tests/R/lme4_data/sleepstudy.csv", "Reaction ~ Days + (Days | Subject)", FALSE),
  fit_one("sleep_uncorrelated", "tests/R/lme4_data/sleepstudy.csv", "Reaction ~ Days + (Days || Subject)", TRUE,
          TRUE),
  fit_one("sleep_intercept", "tests/R/lme4_data/sleepstudy.csv", "Reaction ~ Days + (1 | Subject)", TRUE),
  fit_one("sleep_slope_only", "tests/R/lme4_data/sleepstudy.csv", "Reaction ~ Days + (0 + Days | Subject)", TRUE),
  fit_one("penicillin", "tests/R/lme4_data/Penicillin.csv", "diameter ~ 1 + (1 | plate) + (1 | sample)", TRUE),
  fit_one("penicillin_ml", "tests/R/lme4_data/Penicillin.csv", "diameter ~ 1 + (1 | plate) + (1 | sample)", FALSE),
  fit_one("pastes_nested", "tests/R/lme4_data/Pastes.csv", "strength ~ 1 + (1 | batch/cask)", TRUE, TRUE),
  fit_one("study_slopes", "tests/R/data_slopes.csv", "score ~ case + feat + (1 + case | rater) + (1 | character)",
          TRUE, TRUE),
  fit_one("study_slopes_ml", "tests/R/data_slopes.csv",
          "score ~ case + feat + (1 + case | rater) + (1 | character)", FALSE),
  fit_one("study_interaction_uncorrelated", "tests/R/data_slopes.csv",
          "score ~ case * feat + (1 + feat || rater) + (1 | character)", TRUE),
  fit_one("study_cell_means", "tests/R/data_slopes.csv", "score ~ 0 + case + (0 + case | rater) + (1 | character)",
          TRUE),
  fit_one("study_rank_deficient", "tests/R/data_slopes.csv",
          "score ~ case + feat + feat2 + (1 | rater) + (1 | character)", TRUE),
  fit_one("study_singular", "tests/R/data_singular.csv", "score ~ case + (1 | rater) + (1 | character)", TRUE)
)
out <- list(software = list(R = R.version.string, lme4 = as.character(packageVersion("lme4")),
                            lmerTest = as.character(packageVersion("lmerTest"))),
            cases = setNames(cases, vapply(cases, function(x) x$name, "")))
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE, na = "null"), "tests/R/lmer.json")
