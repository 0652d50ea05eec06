# Reference values for tests/test_glmer.py: lme4's glmer on data the package does not ship for the
# study - lme4's own cbpp (binomial, cbind and weights), grouseticks (Poisson, crossed), VerbAgg
# (binomial 0/1, crossed subjects x items, logit and probit), and two seeded sets made here with
# set.seed (a random slope; Poisson counts with an exposure offset).  lme4's fits use bobyqa with a
# tight rhoend and PIRLS tolerance (1e-12; tighter, PIRLS fails), which leaves its log-likelihood
# within ~1e-5 of the exact Laplace value and its standard errors to a finite-difference Hessian.
# For the canonical links (logit, log) glmmTMB's Laplace approximation is lme4's objective, with
# exact inner modes and an automatic-differentiation Hessian: it is fitted too, with nlminb run to
# its tolerance floor, as the reference for the digits lme4's PIRLS does not give.
# Run from the repository root:  Rscript tests/R/glmer.R   -> tests/R/glmer.json (and the CSVs)
# R is never needed by the package or CI.
suppressPackageStartupMessages({library(lme4); library(glmmTMB); library(emmeans); library(performance)
                                library(jsonlite)})
exact <- glmerControl(optimizer = "bobyqa", tolPwrss = 1e-12,
                      optCtrl = list(rhobeg = 2e-2, rhoend = 1e-12, maxfun = 1e5))
data_dir <- "tests/R/lme4_data"

cbpp <- lme4::cbpp
cbpp$proportion <- cbpp$incidence / cbpp$size
write.csv(cbpp, file.path(data_dir, "cbpp.csv"), row.names = FALSE)
grouse <- lme4::grouseticks[, c("INDEX", "TICKS", "BROOD", "HEIGHT", "YEAR", "LOCATION")]
write.csv(grouse, file.path(data_dir, "grouseticks.csv"), row.names = FALSE)
verb <- lme4::VerbAgg[, c("Anger", "Gender", "item", "resp", "id", "btype", "situ", "mode", "r2")]
verb$r2 <- as.integer(verb$r2 == "Y")
write.csv(verb, file.path(data_dir, "VerbAgg.csv"), row.names = FALSE)

set.seed(20261224)
n_subject <- 40; n_trial <- 30
subject <- rep(sprintf("s%02d", 1:n_subject), each = n_trial)
x <- round(runif(n_subject * n_trial, -1, 1), 3)
u <- MASS::mvrnorm(n_subject, c(0, 0), matrix(c(0.8, 0.2, 0.2, 0.4), 2))
eta <- -0.3 + 0.9 * x + u[match(subject, sprintf("s%02d", 1:n_subject)), 1] +
  u[match(subject, sprintf("s%02d", 1:n_subject)), 2] * x
slopes <- data.frame(subject = subject, x = x, y = rbinom(length(eta), 1, plogis(eta)))
write.csv(slopes, "tests/R/data_glmer_slopes.csv", row.names = FALSE)
site <- rep(sprintf("site%02d", 1:25), each = 12)
exposure <- round(runif(length(site), 0.5, 4), 2)
treated <- rep(c("no", "yes"), length.out = length(site))
mu <- exposure * exp(0.4 + 0.5 * (treated == "yes") + rnorm(25, 0, 0.6)[match(site, unique(site))])
counts <- data.frame(site = site, treated = treated, exposure = exposure, count = rpois(length(mu), mu))
write.csv(counts, "tests/R/data_glmer_counts.csv", row.names = FALSE)

cbpp <- read.csv(file.path(data_dir, "cbpp.csv")); cbpp$period <- factor(cbpp$period); cbpp$herd <- factor(cbpp$herd)
grouse <- read.csv(file.path(data_dir, "grouseticks.csv")); grouse$YEAR <- factor(grouse$YEAR)
verb <- read.csv(file.path(data_dir, "VerbAgg.csv"))
slopes <- read.csv("tests/R/data_glmer_slopes.csv")
counts <- read.csv("tests/R/data_glmer_counts.csv")

describe <- function(m, formula, data_name, family, link, nagq = 1, weights = NULL) {
  s <- summary(m)
  co <- s$coefficients
  vc <- as.data.frame(VarCorr(m))
  re <- as.data.frame(ranef(m, condVar = TRUE))
  list(formula = formula, data = data_name, family = family, link = link, nagq = nagq, weights = weights,
       names = rownames(co), estimate = unname(co[, 1]), se = unname(co[, 2]), z = unname(co[, 3]),
       p = unname(co[, 4]),
       varcorr = list(grp = vc$grp, var1 = ifelse(is.na(vc$var1), NA, vc$var1),
                      var2 = ifelse(is.na(vc$var2), NA, vc$var2), vcov = vc$vcov, sdcor = vc$sdcor),
       loglik = as.numeric(logLik(m)), aic = AIC(m), bic = BIC(m), deviance = unname(s$AICtab["deviance"]),
       df_resid = df.residual(m), singular = isSingular(m), nobs = nobs(m),
       theta = unname(getME(m, "theta")),
       ranef = list(grpvar = as.character(re$grpvar), term = as.character(re$term), grp = as.character(re$grp),
                    condval = re$condval, condsd = re$condsd),
       fitted = unname(head(fitted(m), 10)),
       predict_link_population = unname(head(predict(m, re.form = NA), 10)),
       print = capture.output(print(m)), summary = capture.output(print(s)))
}
fit <- function(formula, data, data_name, family, link, nagq = 1, weights = NULL) {
  fam <- get(family)(link = link)
  w <- if (is.null(weights)) NULL else data[[weights]]
  m <- if (is.null(w)) glmer(as.formula(formula), data, family = fam, nAGQ = nagq, control = exact)
       else glmer(as.formula(formula), data, family = fam, nAGQ = nagq, control = exact, weights = w)
  describe(m, formula, data_name, family, link, nagq, weights)
}

tmb_exact <- glmmTMBControl(optCtrl = list(iter.max = 1e4, eval.max = 1e4, rel.tol = 1e-12))
tmb <- function(formula, data, family, weights = NULL) {
  w <- if (is.null(weights)) NULL else data[[weights]]
  m <- if (is.null(w)) glmmTMB(as.formula(formula), data, family = get(family)(), control = tmb_exact)
       else glmmTMB(as.formula(formula), data, family = get(family)(), control = tmb_exact, weights = w)
  co <- summary(m)$coefficients$cond
  vc <- unlist(lapply(VarCorr(m)$cond, function(s) diag(s)))
  list(names = rownames(co), estimate = unname(co[, 1]), se = unname(co[, 2]),
       loglik = as.numeric(logLik(m)), variances = unname(vc))
}

out <- list(software = list(R = R.version.string, lme4 = as.character(packageVersion("lme4")),
                            glmmTMB = as.character(packageVersion("glmmTMB"))))
out$models <- list(
  cbpp = fit("cbind(incidence, size - incidence) ~ period + (1 | herd)", cbpp, "cbpp", "binomial", "logit"),
  cbpp_weights = fit("proportion ~ period + (1 | herd)", cbpp, "cbpp", "binomial", "logit", weights = "size"),
  cbpp_agq = fit("cbind(incidence, size - incidence) ~ period + (1 | herd)", cbpp, "cbpp", "binomial", "logit",
                 nagq = 10),
  cbpp_cloglog = fit("cbind(incidence, size - incidence) ~ period + (1 | herd)", cbpp, "cbpp", "binomial",
                     "cloglog"),
  grouse = fit("TICKS ~ YEAR + scale(HEIGHT) + (1 | BROOD) + (1 | LOCATION)", grouse, "grouseticks", "poisson",
               "log"),
  verb = fit("r2 ~ Anger + Gender + btype + situ + (1 | id) + (1 | item)", verb, "VerbAgg", "binomial", "logit"),
  verb_probit = fit("r2 ~ Anger + Gender + btype + situ + (1 | id) + (1 | item)", verb, "VerbAgg", "binomial",
                    "probit"),
  slopes = fit("y ~ x + (1 + x | subject)", slopes, "data_glmer_slopes", "binomial", "logit"),
  counts = fit("count ~ treated + offset(log(exposure)) + (1 | site)", counts, "data_glmer_counts", "poisson", "log"),
  counts_agq = fit("count ~ treated + offset(log(exposure)) + (1 | site)", counts, "data_glmer_counts", "poisson",
                   "log", nagq = 7)
)
out$glmmTMB <- list(
  cbpp = tmb("cbind(incidence, size - incidence) ~ period + (1 | herd)", cbpp, "binomial"),
  grouse = tmb("TICKS ~ YEAR + scale(HEIGHT) + (1 | BROOD) + (1 | LOCATION)", grouse, "poisson"),
  verb = tmb("r2 ~ Anger + Gender + btype + situ + (1 | id) + (1 | item)", verb, "binomial"),
  slopes = tmb("y ~ x + (1 + x | subject)", slopes, "binomial"),
  counts = tmb("count ~ treated + offset(log(exposure)) + (1 | site)", counts, "poisson")
)
# after the fit: emmeans on both scales with pairs (odds and rate ratios), joint_tests, r2_nakagawa
frame <- function(x) { d <- as.data.frame(x); lapply(d, function(v) if (is.factor(v)) as.character(v) else v) }
m_cbpp <- glmer(cbind(incidence, size - incidence) ~ period + (1 | herd), cbpp, family = binomial, control = exact)
tmb_counts <- glmmTMB(count ~ treated + offset(log(exposure)) + (1 | site), counts, family = poisson,
                      control = tmb_exact)
r2 <- function(m) { r <- r2_nakagawa(m); list(conditional = unname(r$R2_conditional), marginal = unname(r$R2_marginal)) }
refit <- function(key, data) {
  ref <- out$models[[key]]
  glmer(as.formula(ref$formula), data, family = get(ref$family)(link = ref$link), control = exact)
}
out$posthoc <- list(
  cbpp_link = frame(emmeans(m_cbpp, ~ period)),
  cbpp_response = frame(emmeans(m_cbpp, ~ period, type = "response")),
  cbpp_odds_ratios = frame(pairs(emmeans(m_cbpp, ~ period, type = "response"))),
  cbpp_joint = frame(joint_tests(m_cbpp)),
  counts_response = frame(emmeans(tmb_counts, ~ treated, type = "response", offset = 0)),
  counts_ratios = frame(pairs(emmeans(tmb_counts, ~ treated, type = "response", offset = 0))),
  r2 = list(cbpp = r2(m_cbpp), cbpp_cloglog = r2(refit("cbpp_cloglog", cbpp)), verb = r2(refit("verb", verb)),
            verb_probit = r2(refit("verb_probit", verb)), slopes = r2(refit("slopes", slopes)),
            grouse = r2(refit("grouse", grouse)), counts = r2(refit("counts", counts)))
)
out$software$emmeans <- as.character(packageVersion("emmeans"))
out$software$performance <- as.character(packageVersion("performance"))
out$software$insight <- as.character(packageVersion("insight"))
write_json(out, "tests/R/glmer.json", digits = NA, auto_unbox = TRUE, pretty = TRUE, na = "null")
