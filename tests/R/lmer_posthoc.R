# Reference values for tests/test_lmer_posthoc.py: Kenward-Roger (pbkrtest through lmerTest's
# summary and anova) and estimated marginal means with their pairwise contrasts (emmeans).
# Debian's r-cran-lme4, r-cran-lmertest, r-cran-pbkrtest, r-cran-emmeans.
# Run from the repository root:  Rscript tests/R/lmer_posthoc.R   (about 3 minutes: KR is n x n)
# Writes tests/R/lmer_posthoc.json. R is never needed by the package or CI.
suppressPackageStartupMessages({library(lme4); library(lmerTest); library(emmeans); library(jsonlite)})
slopes <- read.csv("tests/R/data_slopes.csv", stringsAsFactors = TRUE)
sleep <- read.csv("tests/R/lme4_data/sleepstudy.csv"); sleep$Subject <- factor(sleep$Subject)
ctrl <- lmerControl(optimizer = "bobyqa", optCtrl = list(rhobeg = 2e-3, rhoend = 2e-10))
m <- lmerTest::lmer(score ~ case * kind + feat + (1 + case | rater) + (1 | character), data = slopes, control = ctrl)
coefs <- function(s) lapply(setNames(seq_len(nrow(s)), rownames(s)), function(i)
  list(estimate = s[i, "Estimate"], se = s[i, "Std. Error"], df = s[i, "df"], p = s[i, "Pr(>|t|)"]))
ftable <- function(a) lapply(setNames(seq_len(nrow(a)), rownames(a)), function(i)
  list(num_df = a[i, "NumDF"], den_df = a[i, "DenDF"], F = a[i, "F value"], p = a[i, "Pr(>F)"]))
means <- function(e) { d <- as.data.frame(e); lapply(seq_len(nrow(d)), function(i) as.list(d[i, ])) }
emm <- function(spec, by, df, adjust) {
  e <- if (is.null(by)) emmeans(m, spec, lmer.df = df) else emmeans(m, spec, by = by, lmer.df = df)
  list(spec = spec, by = by, ddf = df, adjust = adjust,
       means = means(summary(e)), contrasts = means(summary(pairs(e, adjust = adjust))))
}
emm_options(pbkrtest.limit = 5000)
out <- list(
  software = list(R = R.version.string, lme4 = as.character(packageVersion("lme4")),
                  lmerTest = as.character(packageVersion("lmerTest")),
                  pbkrtest = as.character(packageVersion("pbkrtest")),
                  emmeans = as.character(packageVersion("emmeans"))),
  formula = "score ~ case * kind + feat + (1 + case | rater) + (1 | character)",
  kr_fixed = coefs(summary(m, ddf = "Kenward-Roger")$coefficients),
  kr_anova = ftable(anova(m, type = 3, ddf = "Kenward-Roger")),
  kr_sleep = coefs(summary(lmerTest::lmer(Reaction ~ Days + (Days | Subject), data = sleep, control = ctrl),
                           ddf = "Kenward-Roger")$coefficients),
  emmeans = list(
    emm("case", NULL, "satterthwaite", "tukey"),
    emm("kind", NULL, "satterthwaite", "tukey"),
    emm("kind", "case", "satterthwaite", "holm"),
    emm("kind", NULL, "satterthwaite", "bonferroni"),
    emm("kind", NULL, "kenward-roger", "tukey"))
)
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE, na = "null"), "tests/R/lmer_posthoc.json")
