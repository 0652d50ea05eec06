# The two commands: `make report` (the main job) and `make test` (the test suite).
# Both create .venv, install the package and fetch the dataset when missing.
# Set HLSTUDY_DATA_FROM=DIR to copy the dataset from a local folder instead of downloading.

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: report test test-fast test-lowest docs data lint bench clean

report: data
	$(BIN)/hlstudy report

# Two workers (the CI machine's cores); each test file stays on one worker, so that a file's
# module fixtures (a whole report run) are computed once.  TEST_WORKERS=0 runs in one process.
TEST_WORKERS ?= 2

test: data
	$(BIN)/python -m pytest $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile)

# The inner loop: everything but the tests marked slow (report runs, the browser, notebooks).
test-fast: data
	$(BIN)/python -m pytest $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile) -m "not slow"

# The lowest versions pyproject.toml allows (uv's --resolution lowest-direct) in a second venv: the
# tests whose numbers depend on the numerical libraries (the models, the report and its golden record).
LOWEST ?= .venv-lowest
LOWEST_TESTS ?= tests/test_report.py tests/test_lmer.py tests/test_lmer_anova.py tests/test_lmer_posthoc.py \
	tests/test_rating_model.py tests/test_glmm.py tests/test_ordbeta.py tests/test_likert_model.py \
	tests/test_reliability.py tests/test_power.py tests/test_results_section.py tests/test_r_idioms.py tests/test_glmer.py \
	tests/test_forced_choice.py \
	hlstudy/models

test-lowest: data
	$(PYTHON) -m venv $(LOWEST)-tools
	$(LOWEST)-tools/bin/python -m pip install --quiet "uv>=0.5"
	$(LOWEST)-tools/bin/uv venv --quiet --allow-existing -p $(PYTHON) $(LOWEST)
	VIRTUAL_ENV=$(LOWEST) $(LOWEST)-tools/bin/uv pip install --quiet --resolution lowest-direct -e ".[test]"
	$(LOWEST)/bin/python -m pytest $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile) $(LOWEST_TESTS)

# The documentation site (Sphinx, docs/conf.py says why) into docs/_build/html: warnings are errors,
# the notebooks run against the dataset and the project's cohorts.  DOCS_OPTIONS="-D nb_execution_mode=off"
# builds without running them.
DOCS_OPTIONS ?=

docs: data
	$(BIN)/python -m sphinx -W --keep-going -q -b html $(DOCS_OPTIONS) docs docs/_build/html
	@echo "the site: docs/_build/html/index.html"

data: $(STAMP)
	$(BIN)/hlstudy data fetch

lint: $(STAMP)
	$(BIN)/ruff check hlstudy tests benchmarks docs conftest.py

# The whole commands are timed beside the package of this commit too (the last one before
# issue 27's speed work); BENCH_BEFORE= leaves the before column out.
BENCH_BEFORE ?= f43d6ca

bench: data
	$(BIN)/python -m pytest benchmarks -o python_files="bench_*.py" --benchmark-only -p no:cacheprovider
	$(BIN)/python benchmarks/speed_table.py $(if $(BENCH_BEFORE),--before $(BENCH_BEFORE))

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,docs]"
	touch $(STAMP)

clean:
	rm -rf $(VENV) $(LOWEST) $(LOWEST)-tools .pytest_cache docs/_build docs/_generated
