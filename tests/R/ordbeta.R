# Reference values for tests/test_ordbeta.py: glmmTMB's ordered beta family (Debian's
# r-cran-glmmtmb 1.1.5) on tests/R/data_ordbeta.csv (written by make_bounded_data.py).
# Run from the repository root:  Rscript tests/R/ordbeta.R   -> tests/R/ordbeta.json
# R is never needed by the package or CI.
suppressPackageStartupMessages({library(glmmTMB); library(lme4); library(jsonlite)})
d <- read.csv("tests/R/data_ordbeta.csv")
d$case <- factor(d$case, levels = c("Lowercase", "Uppercase"))
d$y <- d$score / 100
fit_one <- function(formula) {
  elapsed <- system.time(
    m <- glmmTMB(as.formula(formula), data = d, family = ordbeta(), start = list(psi = c(-1, 1)))
  )[["elapsed"]]
  s <- summary(m)$coefficients$cond
  fixed <- lapply(seq_len(nrow(s)), function(i) list(estimate = s[i, "Estimate"], se = s[i, "Std. Error"],
                                                     p = s[i, "Pr(>|z|)"]))
  names(fixed) <- rownames(s)
  vc <- VarCorr(m)$cond
  sdr <- m$sdr
  psi <- m$fit$par[names(m$fit$par) == "psi"]
  list(formula = formula, fixed = fixed,
       sd = list(rater = attr(vc$rater, "stddev")[[1]], character = attr(vc$character, "stddev")[[1]]),
       phi = sigma(m), cutpoints = unname(psi),
       cutpoints_se = unname(sqrt(diag(sdr$cov.fixed))[names(sdr$par.fixed) == "psi"]),
       loglik = as.numeric(logLik(m)), seconds = elapsed)
}
# The Gaussian model's conditional modes on the same data (the three-model comparison uses them)
g <- lmer(score ~ case + (1 | rater) + (1 | character), data = d, REML = TRUE)
re <- ranef(g)
gaussian_modes <- list(rater = as.list(setNames(re$rater[, 1], rownames(re$rater))),
                       character = as.list(setNames(re$character[, 1], rownames(re$character))))
out <- list(
  software = list(R = R.version.string, glmmTMB = as.character(packageVersion("glmmTMB")),
                  lme4 = as.character(packageVersion("lme4"))),
  gaussian_modes = gaussian_modes,
  case = fit_one("y ~ case + (1 | rater) + (1 | character)"),
  covariate = fit_one("y ~ case + x + (1 | rater) + (1 | character)")
)
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE), "tests/R/ordbeta.json")
