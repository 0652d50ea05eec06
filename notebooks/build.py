# ruff: noqa: E501 - each cell's text is one line, as it appears in the notebook
"""Write the notebooks of this folder from the cells below (committed without outputs;
`make test` executes them).  Edit a cell here, then run:  .venv/bin/python notebooks/build.py"""

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

def book(cells):
    nb = new_notebook(cells=[new_markdown_cell(c[1]) if c[0] == "md" else new_code_cell(c[1]) for c in cells])
    nb.metadata["kernelspec"] = {"display_name": "Python 3", "language": "python", "name": "python3"}
    nb.metadata["language_info"] = {"name": "python"}
    for i, c in enumerate(nb.cells):
        c.id = f"cell-{i:02d}"  # fixed ids: regenerating a notebook changes no byte
    return nb

NB = {}
NB["01_dataset_and_tables.ipynb"] = [
("md", "# 1. The demonstration dataset and Tables I-II\n\nThe public dataset: 22 demonstrators, 52 character-case combinations, 3,142 trajectories of x, y, force and time at 40 Hz, and the 52 trajectories the GMM+GMR learner generated from them (100 Hz). `make data` (or `hlstudy data fetch`) puts it in `demonstrations/` and checks every SHA-256. The loaders find the project around this notebook."),
("code", "%matplotlib inline\nimport hlstudy as hl\n\nprint(hl.verify_dataset().summary())\ndemos = hl.load_demonstrations()\ngenerated = hl.load_generated()\ndemos.head()"),
("md", "One row per sample; a trajectory is `(char_id, participant, repetition)`."),
("code", "n_traj = demos.groupby([\"char_id\", \"participant\", \"repetition\"], observed=True).ngroups\nassert n_traj == 3142\nn_traj, len(demos), len(generated)"),
("md", "## Tables I and II, beside the paper's printed values"),
("code", "summaries = hl.dataset_summaries(demos, generated)\nt1, t2 = hl.tables_vs_paper(summaries).values()\nprint(f\"Table I: {t1['match'].sum()} of {len(t1)} match; Table II: {t2['match'].sum()} of {len(t2)} match\")\nt2[~t2[\"match\"]]"),
("md", "The Table II values that do not match are the four standard deviations and the mean path length that the published files do not give (REFERENCES.md). The known data quirks are kept and reported:"),
("code", "hl.find_time_quirks(demos)"),
("md", "## Fig. 3: a recorded trajectory"),
("code", "one = demos.query(\"char_id == 'B_Uppercase' and participant == 2 and repetition == 2\")\nhl.demonstration_figure(one, \"B (uppercase), participant 2, repetition 2\")"),
]
NB["02_ratings_models_boxplot.ipynb"] = [
("md", "# 2. Ratings, the crossed mixed model and the boxplot\n\nThe ratings are the cohorts in `ratings/`, and the first cell says which. The repository ships `ratings/simulated-paper`, SIMULATED by the package's seeded simulator (the study's rating files are not public) and calibrated to the paper's summary numbers; once you add a real cohort, the loaders use the real cohorts instead. Every table and figure says which (the frames carry it: `hl.provenance_of(ratings)`)."),
("code", "%matplotlib inline\nimport hlstudy as hl\n\nratings = hl.load_ratings()\nprint(hl.provenance_of(ratings).sentence())\nd = hl.describe_ratings(ratings)\n{\"n\": d.n, \"mean\": round(d.mean, 2), \"sd\": round(d.sd, 2), \"share above 50\": round(d.share_above_50, 3),\n \"rater means\": (round(d.rater_mean_min, 2), round(d.rater_mean_max, 2))}"),
("code", "d.by_case"),
("md", "## The crossed model: `score ~ case + (1 | rater) + (1 | character)`\n\nREML with Satterthwaite degrees of freedom (checked against lme4 / lmerTest in `tests/R/`), in lme4's formula language: `rater_key` is the rater (unique across cohorts), `char_id` the character."),
("code", "model = hl.lmer(\"score ~ case + (1 | rater_key) + (1 | char_id)\", ratings)\nprint(model.summary())"),
("code", "model.fixed"),
("code", "model.varcorr"),
("md", "## Any model in lme4's formulas: `hl.lmer`\n\nCase varies within raters, so the structure a reviewer asks for adds by-rater case slopes. `hl.lmer` takes lme4's formula language and gives lmerTest's numbers (checked in `tests/R/lmer.R`); on this simulated cohort the slopes' fit is singular, and it says so."),
("code", "data = ratings.rename(columns={\"rater_key\": \"rater_id\", \"char_id\": \"character\"})\nmaximal = hl.lmer(\"score ~ case + (1 + case | rater_id) + (1 | character)\", data)\nprint(maximal.summary())"),
("code", "small = hl.lmer(\"score ~ case + (1 | rater_id) + (1 | character)\", data)\nhl.compare(small, maximal).table"),
("code", "hl.anova(small).table, hl.r2(small)"),
("md", "Inter-rater reliability: Shrout & Fleiss's six forms with psych's names and values (pingouin's layout; ICC2 is McGraw & Wong's ICC(A,1)):"),
("code", "hl.icc(ratings, targets=\"char_id\", raters=\"rater_key\", ratings=\"score\")"),
("md", "## A bounded slider: the ordered beta model\n\nThe slider ends at 0 and 100; real sliders pile up there. The ordered beta model (glmmTMB's `ordbeta`, checked against it in `tests/R/`) models the piles and the values between, with the same crossed intercepts, and reports each term's average marginal effect in points. This simulated cohort has no rating at either end, so both cutpoints are left out, and said so:"),
("code", "ordbeta = hl.ordbeta(\"score ~ case + (1 | rater_key) + (1 | char_id)\", ratings)\nprint(ordbeta.notes())\nordbeta.ame"),
("md", "The Likert answers are ordinal: a cumulative link mixed model (`ordinal::clmm`), `answer ~ item + (1 | rater)`, for Table III's items:"),
("code", "questionnaire = hl.load_questionnaires()   # no rows when the cohorts were added without a questionnaire\nif questionnaire.empty:\n    print(\"No questionnaire in these cohorts: the Likert model needs one (cohort add --questionnaire).\")\nelse:\n    likert = hl.likert_model(questionnaire[questionnaire[\"table\"] == \"influencing_factors\"])\n    display(likert.fixed)"),
("md", "## Fig. 6"),
("code", "ax = hl.boxplot(ratings)\nax.figure"),
]
NB["03_features_and_link.ipynb"] = [
("md", "# 3. Trajectory features and their link to human-likeness\n\nSmoothness (LDLJ, SPARC), the two-thirds power law, force and speed features of every trajectory; then, for each feature, the crossed model `score ~ case + z(feature) + (1|rater) + (1|character)`. With the shipped SIMULATED ratings the links below illustrate the method, not the study's finding; the cell that fits them says which ratings they are."),
("code", "%matplotlib inline\nimport hlstudy as hl\n\nhuman = hl.trajectory_features(hl.load_demonstrations())\ngen = hl.trajectory_features(hl.load_generated(), reference=human)  # + the distance to the humans' own\ngen[[\"char_id\", \"n_strokes\", \"ldlj\", \"sparc\", \"powerlaw_beta\", \"powerlaw_reason\", \"force_cv\", \"humanlike_distance\"]].head(10)"),
("md", "Round letters have nearly constant curvature: the power-law fit is reported as not usable, with the reason, instead of a number."),
("code", "gen.loc[gen[\"powerlaw_beta\"].isna(), [\"char_id\", \"powerlaw_reason\"]]"),
("md", "Human handwriting follows the classic exponent (near -1/3):"),
("code", "human[\"powerlaw_beta\"].describe()"),
("code", "ratings = hl.load_ratings()\nprint(hl.provenance_of(ratings).sentence())\nresult = hl.link_features(ratings, gen, draws=500)\nresult.table[[\"n_characters\", \"estimate\", \"ci95_low\", \"ci95_high\", \"p\", \"p_fdr\", \"spearman_rho\"]].sort_values(\"p\")"),
("code", "result.multi"),
("code", "ax = hl.forest_plot(result.table, simulated=result.simulated)\nax.figure"),
]
NB["04_adding_a_cohort.ipynb"] = [
("md", "# 4. Adding a cohort: from a rating export to the analyses of both cohorts\n\nA new lab sends a wide export (one row per rater, one column per character, slider 0-100). Here we make such a file from a small seeded model (so it is added with `simulated=True` and flagged SIMULATED), add it to a scratch project that holds only the shipped simulated cohort (your own cohorts are not copied anywhere), rerun the analyses with both cohorts, and remove the scratch folder at the end."),
("code", "%matplotlib inline\nimport shutil\nimport tempfile\nfrom pathlib import Path\n\nimport numpy as np\nimport pandas as pd\n\nimport hlstudy as hl\n\nrepository = hl.project()  # the project around this notebook\nscratch = Path(tempfile.mkdtemp()) / \"project\"\nshutil.copytree(repository.ratings / \"simulated-paper\", scratch / \"ratings\" / \"simulated-paper\")\nshutil.copytree(repository.questionnaires, scratch / \"questionnaires\")\nscratch"),
("md", "The export, as a lab would send it (semicolon-separated, slider 0-100, 12 raters):"),
("code", "rng = np.random.default_rng(7)\ncharacters = hl.load_ratings(project=scratch)[\"char_id\"].cat.categories\nscores = (72 + rng.normal(0, 8, (12, 1)) + rng.normal(0, 5, (1, len(characters)))\n          + rng.normal(0, 15, (12, len(characters)))).clip(0, 100).round(1)\nwide = pd.DataFrame(scores, columns=characters).rename_axis(\"char_id\", axis=1)\nwide.insert(0, \"rater\", [f\"B{i:02d}\" for i in range(1, 13)])\nexport = scratch.parent / \"lab-b-export.csv\"\nwide.to_csv(export, sep=\";\", index=False)\nprint(export.read_text()[:300])"),
("code", "report = hl.add_cohort(scratch, export, \"lab-b\", 0, 100, simulated=True, metadata=hl.Metadata(lab=\"second lab (simulated)\"))\nprint(report.summary())"),
("md", "Both cohorts together: the rating model gains a cohort term (the cohorts' raters are distinct levels of the rater factor, `rater_key` = `cohort/rater`)."),
("code", "both = hl.load_ratings(project=scratch)\nprint(both.attrs[\"hlstudy\"], len(both))\nhl.fit_rating_model(both).fixed[[\"estimate\", \"se\", \"df\", \"p\"]]"),
("code", "pd.DataFrame({cohort: {\"mean\": d.mean, \"sd\": d.sd, \"share above 50\": d.share_above_50}\n              for cohort, d in ((c, hl.describe_ratings(g)) for c, g in both.groupby(\"cohort\"))})"),
("md", "The whole report on the updated project is one command: `hlstudy --root <project> report` (it analyses every cohort the same way and says which it used). The scratch project goes:"),
("code", "shutil.rmtree(scratch.parent)\nscratch.parent.exists()"),
]
NB["05_learner.ipynb"] = [
("md", "# 5. The GMM+GMR learner\n\nFrom the human demonstrations of one character to its 100 Hz robot trajectory: 200 arc-length samples per demonstration, the 21 most typical demonstrations, 10 with the modal stroke count, a K = 20 mixture per stroke and Gaussian mixture regression. `hlstudy learn --all` does all 52 (about 9 s on 2 cores)."),
("code", "%matplotlib inline\nimport hlstudy as hl\n\nlearned = hl.learn_character(hl.load_demonstrations(characters=[\"E_Uppercase\"]))\nlearned.to_dict()"),
("code", "learned.trajectory.head()"),
("md", "Against the published trajectory of the same character:"),
("code", "published = hl.load_generated(characters=[\"E_Uppercase\"])\nhl.compare_trajectory(learned.trajectory, published)"),
("code", "hl.generated_figure(learned.tidy_trajectory(), learned.training_frame(), \"E (uppercase), retrained\", reference=published)"),
("md", "The output in the published CSV format (robot-ready):"),
("code", "print(learned.published_csv()[:300])"),
]
NB["06_your_own_design.ipynb"] = [
("md", "# 6. Your own design: a mixed model from a CSV, as you would fit it in R\n\nAny table with one row per observation works. Here: lme4's `sleepstudy` (reaction times of 18 subjects over 10 days of sleep deprivation; `tests/R/lme4_data/`), read as you would read your own file, and ordinal's `wine` ratings for the ordinal model. Each result prints as R prints it, and each number is checked against R in `tests/test_r_idioms.py`."),
("code", "import pandas as pd\nimport hlstudy as hl\n\nsleep = pd.read_csv(\"../tests/R/lme4_data/sleepstudy.csv\")   # your CSV: pd.read_csv(\"my_study.csv\")\nfit = hl.lmer(\"Reaction ~ Days + (Days | Subject)\", sleep)   # lme4::lmer, with lmerTest's tests\nfit"),
("md", "The fit prints as lme4's `print(m)`: the random effects' SDs (subjects differ by about 25 ms at day 0 and 6 ms per day in their slopes, barely correlated) and the fixed effects (251 ms at day 0, 10.5 ms more per day). `fit.summary()` adds lmerTest's t tests. **Satterthwaite's df** (17 here) approximate how much information the test has: the slope varies between 18 subjects, so its test has about 18 - 1 df, not the 180 observations'."),
("code", "print(fit.summary())"),
("md", "F tests of each term, with Satterthwaite's df (lmerTest's default) and with Kenward-Roger's (pbkrtest's; it also adjusts the SEs for small samples). With a balanced design like this one the two agree."),
("code", "hl.anova(fit)"),
("code", "hl.anova(fit, ddf=\"Kenward-Roger\")"),
("md", "Marginal means at chosen days and their contrast (emmeans' `emmeans(m, pairwise ~ Days, at = list(Days = c(0, 9)))`): nine days of deprivation add about 94 ms."),
("code", "hl.emmeans(fit, \"pairwise ~ Days\", at={\"Days\": [0, 9]})"),
("md", "Variance explained (performance's `r2_nakagawa`): the marginal R² by the fixed effects alone, the conditional by fixed and random effects together; a singular fit has no conditional R², and says so."),
("code", "hl.r2(fit)"),
("md", "Is the random slope needed? A likelihood-ratio test of the nested models (lme4's `anova(m0, m1)`; both refitted by ML first). A variance tested at its boundary makes the chi-square p conservative."),
("code", "small = hl.lmer(\"Reaction ~ Days + (1 | Subject)\", sleep)\nhl.anova(small, fit)"),
("md", "Diagnostics: residuals against fitted values (no pattern wanted), normal Q-Q plots of the residuals and of each random effect, and the subjects' conditional modes with their intervals (the most extreme subjects are named)."),
("code", "hl.diagnostics_figure(fit)"),
("md", "## Ordinal answers: a cumulative link mixed model (ordinal's `clmm`)\n\nFive-point ratings of wine bitterness by nine judges, by temperature and contact. The coefficients are log cumulative odds of a higher answer: warm wine is rated higher."),
("code", "wine = pd.read_csv(\"../tests/R/ordinal_data/wine.csv\")\nordinal = hl.clmm(\"rating ~ temp * contact + (1 | judge)\", wine)\nordinal"),
("md", "Post-hoc tests on the ordinal model, as emmeans gives them: the expected answer per temperature (`mode=\"mean.class\"`, 1-5), and the joint Wald tests of every term (df2 = Inf: z-based)."),
("code", "hl.emmeans(ordinal, \"temp\", mode=\"mean.class\")"),
("code", "hl.joint_tests(ordinal)"),
("md", "## Yes/no answers and counts: a generalised linear mixed model (lme4's `glmer`)\n\nContagious bovine pleuropneumonia in 15 herds over four periods (lme4's `cbpp`): of `size` animals, `incidence` fell ill. The response is `cbind(successes, failures)`, as in R; the coefficients are log odds against period 1, with Wald z tests."),
("code", "cbpp = pd.read_csv(\"../tests/R/lme4_data/cbpp.csv\", dtype={\"period\": str, \"herd\": str})\nillness = hl.glmer(\"cbind(incidence, size - incidence) ~ period + (1 | herd)\", cbpp, family=\"binomial\")\nprint(illness.summary())"),
("md", "On the probability scale with the odds ratios between periods (emmeans' `type = \"response\"`): a ratio above 1 means the first period had the higher odds of illness; the tests stay on the log odds scale."),
("code", "hl.emmeans(illness, \"pairwise ~ period\", type=\"response\")"),
("md", "A GLMM has no residuals on its response's scale: the diagnostics are DHARMa's simulated quantile residuals, uniform when the model fits (a straight Q-Q line, flat quartile curves, a dispersion near 1)."),
("code", "hl.diagnostics_figure(illness)"),
]
for name, cells in NB.items():
    nbformat.write(book(cells), HERE / name)
print(f"wrote {len(NB)} notebooks in {HERE}")
