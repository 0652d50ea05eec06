# Reference values for tests/test_forced_choice.py: the forced-choice analysis of the shipped
# SIMULATED forced-choice cohort (ratings/simulated-forced-choice/answers.csv) in R - lme4's glmer
# and glmmTMB for answer ~ source + (1 | rater) + (1 | stimulus), prop.test's Wilson intervals of the
# shares judged human, and d' / criterion with the log-linear correction written out with qnorm.
# glmmTMB (exact inner modes, an automatic-differentiation Hessian) is the reference for the digits
# lme4's PIRLS tolerance does not give (see tests/R/glmer.R).
# Run from the repository root:  Rscript tests/R/forced_choice.R   -> tests/R/forced_choice.json
# R is never needed by the package or CI.
suppressPackageStartupMessages({library(lme4); library(glmmTMB); library(jsonlite)})
answers <- read.csv("ratings/simulated-forced-choice/answers.csv", stringsAsFactors = FALSE)
answers$answer <- as.integer(answers$answer == "human")
answers$source <- factor(answers$source, levels = c("human", "robot"))
exact <- glmerControl(optimizer = "bobyqa", tolPwrss = 1e-12,
                      optCtrl = list(rhobeg = 2e-2, rhoend = 1e-12, maxfun = 1e5))
formula <- answer ~ source + (1 | rater) + (1 | stimulus)
fit <- glmer(formula, data = answers, family = binomial, control = exact)
tmb <- glmmTMB(formula, data = answers, family = binomial,
               control = glmmTMBControl(optCtrl = list(iter.max = 1e4, eval.max = 1e4, rel.tol = 1e-14)))
coefs <- function(estimate, se) lapply(setNames(seq_along(estimate), names(estimate)),
                                       function(i) list(estimate = unname(estimate[i]), se = unname(se[i])))
tmb_fixed <- fixef(tmb)$cond
tmb_se <- sqrt(diag(vcov(tmb)$cond))
robot <- tmb_fixed[["sourcerobot"]] + c(0, -1, 1) * qnorm(0.975) * tmb_se[["sourcerobot"]]
shares <- aggregate(answer ~ char_id + source, data = answers, FUN = function(a) c(sum(a), length(a)))
wilson <- lapply(seq_len(nrow(shares)), function(i) {
  x <- shares$answer[i, 1]; n <- shares$answer[i, 2]
  list(char_id = shares$char_id[i], source = as.character(shares$source[i]), judged_human = x, n = n,
       ci = unname(prop.test(x, n, correct = FALSE)$conf.int[1:2]))
})
sdt <- do.call(rbind, lapply(split(answers, answers$rater), function(g) {
  h <- g$answer[g$source == "human"]; f <- g$answer[g$source == "robot"]
  zh <- qnorm((sum(h) + 0.5) / (length(h) + 1)); zf <- qnorm((sum(f) + 0.5) / (length(f) + 1))
  data.frame(rater = g$rater[1], d_prime = zh - zf, criterion = -(zh + zf) / 2)
}))
out <- list(
  lme4 = list(version = as.character(packageVersion("lme4")), fixed = coefs(fixef(fit), sqrt(diag(vcov(fit)))),
              loglik = as.numeric(logLik(fit)),
              sd = as.list(sapply(VarCorr(fit), function(v) attr(v, "stddev")))),
  glmmTMB = list(version = as.character(packageVersion("glmmTMB")), fixed = coefs(tmb_fixed, tmb_se),
                 loglik = as.numeric(logLik(tmb)),
                 sd = as.list(sapply(VarCorr(tmb)$cond, function(v) attr(v, "stddev")))),
  odds_ratio = list(estimate = exp(robot[1]), ci_low = exp(robot[2]), ci_high = exp(robot[3])),
  wilson = wilson[1:8],
  sdt = lapply(seq_len(nrow(sdt)), function(i) as.list(sdt[i, ])))
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE), "tests/R/forced_choice.json")
