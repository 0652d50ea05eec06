# Reference values for tests/test_likert_model.py: ordinal::clmm (Debian's r-cran-ordinal)
# on tests/R/data_likert.csv (the shipped SIMULATED cohort's Likert answers, long form).
# Run from the repository root:  Rscript tests/R/likert.R   -> tests/R/likert.json
# R is never needed by the package or CI.
suppressPackageStartupMessages({library(ordinal); library(jsonlite)})
d <- read.csv("tests/R/data_likert.csv")
order <- unique(d$item)  # the codebook's order: its first item is the reference
fit_one <- function(rows, nAGQ) {
  s <- d[rows, ]
  s$item <- factor(s$item, levels = order[order %in% s$item])
  s$answer <- factor(s$answer, ordered = TRUE)
  s$rater <- factor(s$rater)
  elapsed <- system.time(m <- clmm(answer ~ item + (1 | rater), data = s, link = "logit", nAGQ = nAGQ))[["elapsed"]]
  co <- summary(m)$coefficients
  entry <- function(i) list(estimate = co[i, "Estimate"], se = co[i, "Std. Error"],
                            p = if ("Pr(>|z|)" %in% colnames(co)) co[i, "Pr(>|z|)"] else NA)
  th <- lapply(names(m$alpha), entry); names(th) <- names(m$alpha)
  it <- lapply(names(m$beta), entry); names(it) <- names(m$beta)
  list(n = nrow(s), nAGQ = nAGQ, thresholds = th, items = it,
       sd_rater = unname(attr(VarCorr(m)$rater, "stddev")), loglik = as.numeric(logLik(m)), seconds = elapsed)
}
tables <- list(III = d$table == "influencing_factors", IV = d$table == "collaboration", all = rep(TRUE, nrow(d)))
out <- list(software = list(R = R.version.string, ordinal = as.character(packageVersion("ordinal"))))
for (name in names(tables)) {
  out[[name]] <- list(laplace = fit_one(tables[[name]], 1), agq = fit_one(tables[[name]], 10))
}
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE), "tests/R/likert.json")
