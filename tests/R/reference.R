# Reference values for tests/test_models.py, from lme4 + lmerTest (Debian's r-cran-lme4,
# r-cran-lmertest). Run from the repository root:  Rscript tests/R/reference.R
# Writes tests/R/reference.json. R is never needed by the package or CI.
suppressPackageStartupMessages({library(lme4); library(lmerTest)})
fit_one <- function(file, formula) {
  d <- read.csv(file)
  d$case <- factor(d$case, levels = c("Lowercase", "Uppercase"))
  m <- lmerTest::lmer(as.formula(formula), data = d, REML = TRUE,
                      control = lmerControl(optimizer = "bobyqa"))
  s <- summary(m, ddf = "Satterthwaite")$coefficients
  vc <- as.data.frame(VarCorr(m))
  fixed <- lapply(seq_len(nrow(s)), function(i) list(estimate = s[i, "Estimate"], se = s[i, "Std. Error"],
                                                     df = s[i, "df"], p = s[i, "Pr(>|t|)"]))
  names(fixed) <- rownames(s)
  list(file = basename(file), formula = formula,
       fixed = fixed,
       variance = list(rater = vc$vcov[vc$grp == "rater"], character = vc$vcov[vc$grp == "character"],
                       residual = vc$vcov[vc$grp == "Residual"]),
       reml_criterion = unname(REMLcrit(m)))
}
out <- list(
  software = list(R = R.version.string, lme4 = as.character(packageVersion("lme4")),
                  lmerTest = as.character(packageVersion("lmerTest"))),
  case = fit_one("tests/R/data_case.csv", "score ~ case + (1 | rater) + (1 | character)"),
  covariate = fit_one("tests/R/data_covariate.csv", "score ~ case + x + (1 | rater) + (1 | character)")
)
to_json <- function(x, indent = 0) {
  pad <- strrep("  ", indent)
  if (is.list(x)) {
    keys <- names(x)
    items <- vapply(seq_along(x), function(i) paste0(pad, "  \"", keys[i], "\": ", to_json(x[[i]], indent + 1)), "")
    return(paste0("{\n", paste(items, collapse = ",\n"), "\n", pad, "}"))
  }
  if (is.character(x)) return(paste0("\"", x, "\""))
  formatC(x, digits = 15, format = "g")
}
writeLines(to_json(out), "tests/R/reference.json")
