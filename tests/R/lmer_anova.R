# Reference values for tests/test_lmer_anova.py: lmerTest's anova() (type III and I, Satterthwaite),
# lme4's anova(m0, m1, ...), performance's r2_nakagawa. Debian's r-cran-lme4, r-cran-lmertest,
# r-cran-performance. Run from the repository root:  Rscript tests/R/lmer_anova.R
# Writes tests/R/lmer_anova.json. R is never needed by the package or CI.
suppressPackageStartupMessages({library(lme4); library(lmerTest); library(performance); library(jsonlite)})
slopes <- read.csv("tests/R/data_slopes.csv", stringsAsFactors = TRUE)
sleep <- read.csv("tests/R/lme4_data/sleepstudy.csv"); sleep$Subject <- factor(sleep$Subject)
ctrl <- lmerControl(optimizer = "bobyqa", optCtrl = list(rhobeg = 2e-3, rhoend = 2e-10))
fit <- function(formula, data, reml = TRUE) lmerTest::lmer(as.formula(formula), data = data, REML = reml,
                                                             control = ctrl)
table_of <- function(a) lapply(setNames(seq_len(nrow(a)), rownames(a)), function(i)
  list(sum_sq = a[i, "Sum Sq"], mean_sq = a[i, "Mean Sq"], num_df = a[i, "NumDF"], den_df = a[i, "DenDF"],
       F = a[i, "F value"], p = a[i, "Pr(>F)"]))
anova_case <- function(name, file, data, formula, type, reml = TRUE) {
  m <- fit(formula, data, reml)
  list(name = name, file = file, formula = formula, reml = reml, type = type,
       terms = table_of(anova(m, type = type, ddf = "Satterthwaite")))
}
r2_case <- function(name, file, data, formula) {
  r <- r2_nakagawa(fit(formula, data))
  list(name = name, file = file, formula = formula, marginal = unname(r$R2_marginal),
       conditional = unname(r$R2_conditional))
}
cmp <- anova(fit("Reaction ~ Days + (1 | Subject)", sleep), fit("Reaction ~ Days + (Days || Subject)", sleep),
             fit("Reaction ~ Days + (Days | Subject)", sleep))
out <- list(
  software = list(R = R.version.string, lme4 = as.character(packageVersion("lme4")),
                  lmerTest = as.character(packageVersion("lmerTest")),
                  performance = as.character(packageVersion("performance"))),
  anova = list(
    anova_case("slopes_numeric", "data_slopes.csv", slopes,
               "score ~ case * feat + (1 + case | rater) + (1 | character)", 3),
    anova_case("slopes_factors", "data_slopes.csv", slopes,
               "score ~ case * kind + (1 + case | rater) + (1 | character)", 3),
    anova_case("slopes_factors_type1", "data_slopes.csv", slopes,
               "score ~ case * kind + (1 + case | rater) + (1 | character)", 1),
    anova_case("slopes_factors_ml", "data_slopes.csv", slopes,
               "score ~ kind + case + (1 + case | rater) + (1 | character)", 3, FALSE),
    anova_case("sleep_one_term", "sleepstudy.csv", sleep, "Reaction ~ Days + (Days | Subject)", 3)),
  compare = list(formulas = rownames(cmp), npar = cmp$npar, AIC = cmp$AIC, BIC = cmp$BIC, logLik = cmp$logLik,
                 deviance = cmp$deviance, Chisq = cmp$Chisq, Df = cmp$Df, p = cmp[["Pr(>Chisq)"]]),
  r2 = list(
    r2_case("slopes", "data_slopes.csv", slopes, "score ~ case + feat + (1 + case | rater) + (1 | character)"),
    r2_case("intercepts", "data_slopes.csv", slopes, "score ~ case * kind + (1 | rater) + (1 | character)"),
    r2_case("sleep", "sleepstudy.csv", sleep, "Reaction ~ Days + (Days | Subject)"))
)
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE, na = "null"), "tests/R/lmer_anova.json")
