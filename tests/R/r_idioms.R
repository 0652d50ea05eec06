# Reference values for tests/test_r_idioms.py: what an R user writes without thinking - results as
# R prints them, factor levels as the user set them, R's functions inside formulas, emmeans specs.
# lme4 / lmerTest / emmeans / ordinal (Debian's r-cran-* packages) on lme4's sleepstudy and ordinal's
# soup and wine (tests/R/lme4_data, tests/R/ordinal_data). lmer fits use bobyqa with rhoend = 1e-12,
# so that R's printed digits are those of the exact optimum (lme4's default stops ~1e-5 short).
# Run from the repository root:  Rscript tests/R/r_idioms.R   -> tests/R/r_idioms.json
# R is never needed by the package or CI.
suppressPackageStartupMessages({library(lmerTest); library(emmeans); library(ordinal); library(jsonlite)})
exact <- lmerControl(optimizer = "bobyqa", optCtrl = list(rhobeg = 2e-2, rhoend = 1e-12, maxfun = 1e5))
sleep <- read.csv("tests/R/lme4_data/sleepstudy.csv")
sleep$t <- exp(sleep$Days / 10)
soup <- read.csv("tests/R/ordinal_data/soup.csv")
soup$SURENESS <- factor(soup$SURENESS, ordered = TRUE)
soup$GENDER <- factor(soup$GENDER, levels = c("Male", "Female"))
soup$AGEGROUP <- factor(soup$AGEGROUP, ordered = TRUE)   # levels sorted: 18-30 < 31-50 < 51-65 < 65+
soup$RESP <- factor(soup$RESP)
wine <- read.csv("tests/R/ordinal_data/wine.csv")
wine$rating <- factor(wine$rating, ordered = TRUE)

fixed <- function(m) {
  s <- summary(m)$coefficients
  list(names = rownames(s), estimate = unname(s[, 1]), se = unname(s[, 2]))
}
printed <- function(x) capture.output(print(x))
lmer_case <- function(formula, data, ...) {
  m <- lmer(as.formula(formula), data, control = exact, ...)
  c(list(formula = formula, loglik = as.numeric(logLik(m))), fixed(m))
}
out <- list(software = list(R = R.version.string, lme4 = as.character(packageVersion("lme4")),
                            lmerTest = as.character(packageVersion("lmerTest")),
                            emmeans = as.character(packageVersion("emmeans")),
                            ordinal = as.character(packageVersion("ordinal"))))

# 1. printing
m_reml <- lmer(Reaction ~ Days + (Days | Subject), sleep, control = exact)
m_ml <- lmer(Reaction ~ Days + (1 | Subject), sleep, REML = FALSE, control = exact)
m_slopes <- lmer(Reaction ~ Days + (Days | Subject), sleep, REML = FALSE, control = exact)
m_wine <- clmm(rating ~ temp + contact + (1 | judge), data = wine)
out$print <- list(lmer_reml = printed(m_reml), lmer_ml = printed(m_ml),
                  anova = printed(anova(m_reml)),
                  compare = printed(anova(m_ml, m_slopes)), clmm = printed(m_wine))

# 2. factor levels as set: GENDER's reference is Male, AGEGROUP ordered (contr.poly)
soup_fit <- clmm(SURENESS ~ PROD + GENDER + (1 | RESP), data = soup)
out$soup_gender <- list(formula = "SURENESS ~ PROD + GENDER + (1 | RESP)",
                        names = names(coef(soup_fit)), estimate = unname(coef(soup_fit)),
                        loglik = as.numeric(logLik(soup_fit)))
soup$sure <- as.numeric(as.character(soup$SURENESS))
out$lmer_ordered <- lmer_case("sure ~ AGEGROUP + GENDER + (1 | RESP)", soup)
sum_fit <- lmer(sure ~ PROD * GENDER + (1 | RESP), soup, control = exact,
                contrasts = list(PROD = "contr.sum", GENDER = "contr.sum"))
a3 <- anova(sum_fit, type = 3)
out$lmer_sum <- c(list(formula = "sure ~ PROD * GENDER + (1 | RESP)", loglik = as.numeric(logLik(sum_fit))),
                  fixed(sum_fit), list(anova_F = unname(a3[["F value"]]), anova_df = unname(a3[["DenDF"]])))

# 3. R's functions in formulas
out$transforms <- list(
  lmer_case("Reaction ~ factor(Days) + (1 | Subject)", sleep),
  lmer_case("log(Reaction) ~ scale(Days) + I(Days^2) + (1 | Subject)", sleep),
  lmer_case("Reaction ~ poly(Days, 2) + (1 | Subject)", sleep),
  lmer_case("Reaction ~ poly(Days, 3, raw = TRUE) + (1 | Subject)", sleep),
  lmer_case("Reaction ~ Days + offset(log(t)) + (1 | Subject)", sleep),
  lmer_case("sqrt(Reaction) ~ log10(Days + 1) + exp(Days/10) + (1 + scale(Days) | Subject)", sleep),
  lmer_case("Reaction ~ C(factor(Days > 4), contr.sum) + (1 | Subject)", sleep)
)
# emmeans on a grid of the original variable
m_poly <- lmer(Reaction ~ poly(Days, 2) + (1 | Subject), sleep, control = exact)
e_poly <- summary(emmeans(m_poly, ~ Days, at = list(Days = c(0, 5, 9))))
m_fac <- lmer(Reaction ~ factor(Days) + (1 | Subject), sleep, control = exact)
e_fac <- summary(emmeans(m_fac, ~ Days))
m_scale <- lmer(Reaction ~ scale(Days) + (1 | Subject), sleep, control = exact)
e_scale <- summary(emmeans(m_scale, ~ Days, at = list(Days = c(2, 7))))
out$emmeans <- list(poly = list(emmean = e_poly$emmean, se = e_poly$SE, df = e_poly$df),
                    factor = list(levels = as.character(e_fac$Days), emmean = e_fac$emmean, se = e_fac$SE),
                    scale = list(emmean = e_scale$emmean, se = e_scale$SE))

# 6. idioms: emmeans' formula specs and at= on a numeric variable
m_case <- lmer(sure ~ PROD * GENDER + (1 | RESP), soup, control = exact)
pw <- emmeans(m_case, pairwise ~ PROD | GENDER)
pw_c <- summary(pw$contrasts)
days <- summary(emmeans(m_reml, revpairwise ~ Days, at = list(Days = c(0, 5)))$contrasts)
out$idioms <- list(by_gender = list(contrast = as.character(pw_c$contrast), GENDER = as.character(pw_c$GENDER),
                                    estimate = pw_c$estimate, se = pw_c$SE, df = pw_c$df, p = pw_c$p.value),
                   days = list(contrast = as.character(days$contrast), estimate = days$estimate, se = days$SE,
                               df = days$df))

# 5. post-hoc tests on every model: emmeans on clmm (latent, mean.class, prob) and on glmmTMB's ordbeta
# (link, response), joint_tests (lmer with Satterthwaite df, clmm, ordbeta), likelihood-ratio tests
suppressPackageStartupMessages(library(glmmTMB))
emm_options(lmer.df = "satterthwaite")
means <- function(e) { s <- summary(e); list(estimate = s[[ncol(s) - 4]], se = s$SE, df = s$df) }
c2 <- clmm(rating ~ temp * contact + (1 | judge), data = wine)
c1 <- clmm(rating ~ temp + (1 | judge), data = wine)
pc <- summary(pairs(emmeans(c2, ~ temp | contact)))
jt <- function(m) { j <- joint_tests(m); list(terms = as.character(j[["model term"]]), df1 = j$df1, df2 = j$df2,
                                             F = j$F.ratio) }
ob_data <- read.csv("tests/R/data_ordbeta.csv"); ob_data$y <- ob_data$score / 100
ob <- glmmTMB(y ~ case * x + (1 | rater) + (1 | character), data = ob_data, family = ordbeta(),
              start = list(psi = c(-1, 1)))
ob0 <- glmmTMB(y ~ case + (1 | rater) + (1 | character), data = ob_data, family = ordbeta(),
               start = list(psi = c(-1, 1)))
slopes <- read.csv("tests/R/data_slopes.csv")
lm_fit <- lmer(score ~ case * feat + (1 | rater) + (1 | character), slopes, control = exact)
a_clmm <- anova(c1, c2); a_ob <- anova(ob0, ob)
out$posthoc <- list(
  clmm_latent = means(emmeans(c2, ~ temp)), clmm_mean_class = means(emmeans(c2, ~ temp, mode = "mean.class")),
  clmm_prob = means(emmeans(c2, ~ temp | rating, mode = "prob")),
  clmm_pairs = list(estimate = pc$estimate, se = pc$SE, p = pc$p.value),
  ordbeta_link = means(emmeans(ob, ~ case)),
  ordbeta_response = means(emmeans(ob, ~ case, type = "response")),
  joint_clmm = jt(c2), joint_ordbeta = jt(ob), joint_lmer = jt(lm_fit),
  lrt_clmm = list(chisq = a_clmm$LR.stat[2], df = a_clmm$df[2], p = a_clmm[["Pr(>Chisq)"]][2]),
  lrt_ordbeta = list(chisq = a_ob$Chisq[2], df = a_ob[["Chi Df"]][2], p = a_ob[["Pr(>Chisq)"]][2]))

# 7. R² of a singular fit (performance's r2_nakagawa: conditional NA, marginal without the random variances)
suppressPackageStartupMessages(library(performance))
singular <- lmer(score ~ case + (1 | rater) + (1 | character), read.csv("tests/R/data_singular.csv"), control = exact)
r2s <- suppressWarnings(r2_nakagawa(singular))
out$r2_singular <- list(singular = isSingular(singular), marginal = unname(r2s$R2_marginal),
                        conditional = if (is.na(r2s$R2_conditional)) NULL else unname(r2s$R2_conditional),
                        performance = as.character(packageVersion("performance")))
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE), "tests/R/r_idioms.json")
