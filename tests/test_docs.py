"""The documentation site (docs/): it builds with warnings as errors, lists every public name, and
its pages, opened in a real headless Chromium, link only to pages and anchors that exist."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
from experiment_browser import browser_missing, chromium, serve

REPOSITORY = Path(__file__).resolve().parents[1]
DOCS = REPOSITORY / "docs"


def test_the_api_reference_lists_every_public_name_once():
    import hlstudy as hl

    listed = re.findall(r"^   (\w+)$", (DOCS / "api.rst").read_text(encoding="utf-8"), flags=re.M)
    public = [name for name in hl.__all__ if name != "__version__"]
    assert sorted(listed) == sorted(public)
    assert len(listed) == len(set(listed))


def test_every_page_of_the_site_is_in_its_table_of_contents():
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    toctree = index.split("```{toctree}")[1].split("```")[0].split()
    pages = {p.stem for p in DOCS.glob("*.md") if p.stem != "index"} | {"api"}
    assert pages <= set(toctree), pages - set(toctree)


def test_the_readme_is_short_and_links_into_the_site():
    readme = (REPOSITORY / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 200
    linked = set(re.findall(r"\]\((docs/[\w-]+\.(?:md|rst))\)", readme))
    assert linked, "the README links into the site"
    assert all((REPOSITORY / page).is_file() for page in linked), linked
    assert not re.search(r"\b(?:January|February|March|April|May|June|July|August|September|October|November|"
                         r"December) 20\d\d\b", readme), "dated timings belong in benchmarks/README.md"


class _Anchors(HTMLParser):
    """The ids and names a page defines (what a ``#fragment`` may point at)."""

    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for key, value in attrs:
            if key in ("id", "name") and value:
                self.ids.add(value)


def _anchors(page: Path) -> set[str]:
    parser = _Anchors()
    parser.feed(page.read_text(encoding="utf-8"))
    return parser.ids


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site built as `make docs` builds it (warnings are errors), without running the
    notebooks (tests/test_notebooks.py runs them): a warning fails this fixture with Sphinx's text."""
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                           "-D", "nb_execution_mode=off", "-d", str(out / ".doctrees"), str(DOCS), str(out / "html")],
                          capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"}, timeout=600)
    assert done.returncode == 0, done.stderr[-4000:]
    return out / "html"


@pytest.mark.slow
def test_the_site_builds_clean_with_a_page_per_public_name(site):
    import hlstudy as hl

    for name in (n for n in hl.__all__ if n != "__version__"):
        assert (site / "_generated" / "api" / f"hlstudy.{name}.html").is_file(), name
    for page in ("getting-started", "outputs", "cohorts", "experiment", "models", "engine", "api", "cli",
                 "architecture", "benchmarks", "_generated/cli", "_generated/notebooks/06_your_own_design"):
        assert (site / f"{page}.html").is_file(), page
    cli = (site / "_generated" / "cli.html").read_text(encoding="utf-8")
    assert "hlstudy cohort add" in cli and "--drop-personal" in cli   # generated from the parser


@pytest.mark.slow
@pytest.mark.parametrize("page", ["index.html", "_generated/api/hlstudy.lmer.html"])
def test_a_page_opened_in_chromium_links_only_to_what_exists(site, page, tmp_path):
    missing = browser_missing()
    if missing:
        if os.environ.get("HLSTUDY_REQUIRE_BROWSER"):
            pytest.fail(missing)
        pytest.skip(missing)
    with serve(site) as address, chromium(tmp_path / "downloads") as driver:
        driver.get(f"{address}/{page}")
        title = driver.title
        # every link the reader can click, as the browser resolved it (theme, navigation and body)
        links = driver.execute_script("return Array.from(document.querySelectorAll('a[href]'), a => a.href)")
    assert "hlstudy" in title
    inside = [link for link in links if link.startswith(address)]
    assert len(inside) >= 20, links   # the navigation and the page's own links
    broken = []
    for link in sorted(set(inside)):
        parts = urlsplit(link)
        target = site / unquote(parts.path).lstrip("/")
        if target.is_dir():
            target = target / "index.html"
        if not target.is_file():
            broken.append(link)
        elif parts.fragment and target.suffix == ".html" and unquote(parts.fragment) not in _anchors(target):
            broken.append(link)
    assert not broken, broken
    outside = {urlsplit(link).netloc for link in links if not link.startswith(address)}
    assert outside <= {"www.sphinx-doc.org", "pydata-sphinx-theme.readthedocs.io", "github.com"}, outside


def test_the_readme_s_model_example_runs_as_written(monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    readme = (REPOSITORY / "README.md").read_text(encoding="utf-8")
    block = readme.split("## Your own model, as in R", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(REPOSITORY)   # its paths are the repository's, as a reader runs it from there
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102 - the README's own example
    fit = namespace["fit"]
    assert fit.fixed.loc["Days", "df"] == pytest.approx(17.0, abs=1e-3)   # lmerTest's Satterthwaite df
    assert "Linear mixed model fit by REML" in repr(fit)
    assert namespace["ill"].fixed.index.tolist() == ["(Intercept)", "period2", "period3", "period4"]
