# Reference values for tests/test_glmm.py: glmmTMB's ordered beta family (Debian's r-cran-glmmtmb
# 1.1.5) with a correlated by-rater random slope, on tests/R/data_ordbeta_slopes.csv (written by
# make_glmm_data.py; 6 NA scores, which glmmTMB drops as hl.ordbeta does).
# Run from the repository root:  Rscript tests/R/ordbeta_slopes.R   -> tests/R/ordbeta_slopes.json
# R is never needed by the package or CI.
suppressPackageStartupMessages({library(glmmTMB); library(jsonlite)})
d <- read.csv("tests/R/data_ordbeta_slopes.csv")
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
  sds <- unlist(lapply(names(vc), function(g) {
    x <- attr(vc[[g]], "stddev"); setNames(as.list(x), paste(g, names(x), sep = "/")) }), recursive = FALSE)
  corr <- unlist(lapply(names(vc), function(g) {
    x <- attr(vc[[g]], "correlation"); if (is.null(x) || nrow(x) < 2) list() else
      setNames(list(x[2, 1]), paste(g, "corr", sep = "/")) }), recursive = FALSE)
  sdr <- m$sdr
  psi <- m$fit$par[names(m$fit$par) == "psi"]
  list(formula = formula, fixed = fixed, sd = sds, corr = corr, phi = sigma(m), cutpoints = unname(psi),
       cutpoints_se = unname(sqrt(diag(sdr$cov.fixed))[names(sdr$par.fixed) == "psi"]),
       loglik = as.numeric(logLik(m)), nobs = nobs(m), seconds = elapsed)
}
out <- list(
  software = list(R = R.version.string, glmmTMB = as.character(packageVersion("glmmTMB"))),
  slope = fit_one("y ~ case + x + (1 + x | rater) + (1 | character)"),
  uncorrelated = fit_one("y ~ case + x + (1 + x || rater) + (1 | character)")
)
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE), "tests/R/ordbeta_slopes.json")
