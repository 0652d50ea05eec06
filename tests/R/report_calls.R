# Runs every R call the report prints (tests/R/report_calls.txt, written by make_report_calls.py)
# on tests/R/data_ordbeta.csv as the calls' own text says: a data frame `ratings` with the
# formula's columns and `wide` (characters x raters).  Records per call "ok" or R's error, and the
# log-likelihood of each model fitted, for tests/test_results_section.py.
# Run from the repository root:  Rscript tests/R/report_calls.R   -> tests/R/report_calls.json
suppressPackageStartupMessages({library(lmerTest); library(glmmTMB); library(emmeans); library(performance);
                                library(psych); library(jsonlite)})
calls <- readLines("tests/R/report_calls.txt")
ratings <- read.csv("tests/R/data_ordbeta.csv")
wide <- tapply(ratings$score, list(ratings$character, ratings$rater), mean)
run <- function(call) {
  tryCatch({
    value <- withVisible(eval(parse(text = call), envir = globalenv()))$value
    ll <- if (inherits(value, c("merMod", "glmmTMB"))) as.numeric(logLik(value)) else NULL
    list(call = call, outcome = "ok", loglik = ll)
  }, error = function(e) list(call = call, outcome = conditionMessage(e), loglik = NULL))
}
out <- list(software = list(R = R.version.string, lmerTest = as.character(packageVersion("lmerTest")),
                            glmmTMB = as.character(packageVersion("glmmTMB")),
                            emmeans = as.character(packageVersion("emmeans")),
                            performance = as.character(packageVersion("performance")),
                            psych = as.character(packageVersion("psych"))),
            results = lapply(calls, run))
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE, null = "null"), "tests/R/report_calls.json")
