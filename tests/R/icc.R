# Reference ICCs for tests/test_reliability.py, from psych (Debian's r-cran-psych): ICC2 and ICC2k,
# and all six forms with their F tests and bounds.
# Run from the repository root:  Rscript tests/R/icc.R   (writes tests/R/icc.json)
# Complete data: psych::ICC(lmer = FALSE), the ANOVA estimates and F-based intervals (McGraw & Wong 1996).
# Missing cells: psych::ICC(lmer = TRUE), whose estimates come from lme4's REML variance
# components. R is never needed by the package or CI.
suppressPackageStartupMessages(library(psych))
wide <- function(d) {
  m <- tapply(d$score, list(d$character, d$rater), mean)
  as.data.frame(m)
}
forms <- function(res) {
  r <- res$results
  lapply(setNames(seq_len(nrow(r)), r$type), function(i)
    list(ICC = r[i, "ICC"], F = r[i, "F"], df1 = r[i, "df1"], df2 = r[i, "df2"], p = r[i, "p"],
         low = r[i, "lower bound"], high = r[i, "upper bound"]))
}
pick <- function(res) {
  r <- res$results
  list(ICC2 = r["Single_random_raters", "ICC"], ICC2_low = r["Single_random_raters", "lower bound"],
       ICC2_high = r["Single_random_raters", "upper bound"], ICC2k = r["Average_random_raters", "ICC"],
       ICC2k_low = r["Average_random_raters", "lower bound"], ICC2k_high = r["Average_random_raters", "upper bound"])
}
d <- read.csv("tests/R/data_case.csv")
complete <- wide(d)
# Missing cells: drop a seeded 15 % of the ratings (the same rows the Python test drops).
holes <- read.csv("tests/R/icc_dropped_rows.csv")$row
incomplete <- wide(d[-holes, ])
out <- list(
  software = list(R = R.version.string, psych = as.character(packageVersion("psych")),
                  lme4 = as.character(packageVersion("lme4"))),
  complete = pick(ICC(complete, lmer = FALSE)),
  missing = pick(ICC(incomplete, lmer = TRUE)),
  complete_forms = forms(ICC(complete, lmer = FALSE)),
  missing_forms = forms(ICC(incomplete, lmer = TRUE)),
  n_dropped = length(holes)
)
to_json <- function(x, indent = 0) {
  pad <- strrep("  ", indent)
  if (is.list(x) && length(x) == 0) return("{}")
  if (is.list(x)) {
    keys <- names(x)
    items <- vapply(seq_along(x), function(i) paste0(pad, "  \"", keys[i], "\": ", to_json(x[[i]], indent + 1)), "")
    return(paste0("{\n", paste(items, collapse = ",\n"), "\n", pad, "}"))
  }
  if (is.character(x)) return(paste0("\"", x, "\""))
  formatC(x, digits = 15, format = "g")
}
writeLines(to_json(out), "tests/R/icc.json")
