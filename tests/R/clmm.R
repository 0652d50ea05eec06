# Reference values for tests/test_clmm.py: ordinal::clmm (Debian's r-cran-ordinal 2022.11) on
# ordinal's own data sets (tests/R/ordinal_data: wine, soup, written by write.csv from the package).
# Run from the repository root:  Rscript tests/R/clmm.R   -> tests/R/clmm.json
# R is never needed by the package or CI.
suppressPackageStartupMessages({library(ordinal); library(jsonlite)})
wine <- read.csv("tests/R/ordinal_data/wine.csv")
wine$rating <- factor(wine$rating, ordered = TRUE)
for (v in c("temp", "contact", "bottle", "judge")) wine[[v]] <- factor(wine[[v]])
soup <- read.csv("tests/R/ordinal_data/soup.csv")
soup$SURENESS <- factor(soup$SURENESS, ordered = TRUE)
for (v in c("RESP", "PROD", "DAY", "GENDER")) soup[[v]] <- factor(soup[[v]])
soup$PROD <- relevel(soup$PROD, "Ref")
fit_one <- function(formula, data, ...) {
  elapsed <- system.time(m <- clmm(as.formula(formula), data = data, ...))[["elapsed"]]
  s <- summary(m)$coefficients
  coefs <- lapply(seq_len(nrow(s)), function(i) list(estimate = s[i, 1], se = s[i, 2], z = s[i, 3],
                                                     p = if (ncol(s) >= 4) s[i, 4] else NA))
  names(coefs) <- rownames(s)
  vc <- VarCorr(m)
  sds <- unlist(lapply(names(vc), function(g) {
    x <- attr(vc[[g]], "stddev"); setNames(as.list(x), paste(g, names(x), sep = "/")) }), recursive = FALSE)
  corr <- unlist(lapply(names(vc), function(g) {
    x <- attr(vc[[g]], "correlation"); if (is.null(x) || nrow(x) < 2) list() else
      setNames(list(x[2, 1]), paste(g, "corr", sep = "/")) }), recursive = FALSE)
  list(formula = formula, args = list(...), coefficients = coefs, sd = sds, corr = corr,
       loglik = as.numeric(logLik(m)), aic = AIC(m), nobs = nobs(m), seconds = elapsed)
}
out <- list(
  software = list(R = R.version.string, ordinal = as.character(packageVersion("ordinal"))),
  wine_laplace = fit_one("rating ~ temp + contact + (1 | judge)", wine),
  wine_agq = fit_one("rating ~ temp + contact + (1 | judge)", wine, nAGQ = 10),
  wine_interaction = fit_one("rating ~ temp * contact + (1 | judge)", wine),
  wine_probit = fit_one("rating ~ temp + contact + (1 | judge)", wine, link = "probit"),
  wine_equidistant = fit_one("rating ~ temp + contact + (1 | judge)", wine, threshold = "equidistant"),
  wine_symmetric = fit_one("rating ~ temp + contact + (1 | judge)", wine, threshold = "symmetric"),
  wine_crossed = fit_one("rating ~ temp + contact + (1 | judge) + (1 | bottle)", wine),
  soup_crossed = fit_one("SURENESS ~ PROD + (1 | RESP) + (1 | PRODID)", soup),
  soup_nested = fit_one("SURENESS ~ PROD + (1 | RESP) + (1 | RESP:DAY)", soup),
  soup_slope = fit_one("SURENESS ~ PROD + (1 + PROD | RESP)", soup),
  soup_symmetric_even = fit_one("SURENESS ~ PROD + (1 | RESP)", soup, threshold = "symmetric")
)
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE, na = "null"), "tests/R/clmm.json")
