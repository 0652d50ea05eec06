"""Sphinx configuration of hlstudy's documentation site (``make docs``).

Sphinx, not MkDocs: the docstrings are numpydoc with reStructuredText roles (``:func:``,
``:class:``) and ``Examples`` sections, which numpydoc renders as written and MkDocs'
mkdocstrings would show as raw text; the field's libraries (numpy, scipy, pandas, statsmodels,
pingouin) document themselves with Sphinx + numpydoc, so our users know the layout; and MyST-NB
renders the notebooks, executed at build time, beside pages written in Markdown (which GitHub
shows too, so the README can link into them).

Generated at each build into ``docs/_generated/`` (git-ignored): the command-line reference
(from the argument parser itself), the notebooks (copied from ``notebooks/``, with the R example
tables notebook 6 reads) and autosummary's page per public name.  ``-D nb_execution_mode=off``
builds without running the notebooks.
"""

from __future__ import annotations

import argparse
import os
import shutil
import textwrap
from pathlib import Path

DOCS = Path(__file__).resolve().parent
REPOSITORY = DOCS.parent
GENERATED = DOCS / "_generated"

project = "hlstudy"
author = "the hlstudy developers"
copyright = "2026, the hlstudy developers"  # noqa: A001 - Sphinx's name

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "myst_nb",
]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "**.ipynb_checkpoints", "make_screenshots.py", "_generated/tests"]
# Sphinx's "more than one target" warnings for the README-style anchors are real faults: keep all.
suppress_warnings: list[str] = []

myst_heading_anchors = 3

autosummary_generate = True
autodoc_default_options = {"members": False}
autodoc_typehints = "none"  # the signature shows them; numpydoc's Parameters say them in words
numpydoc_show_class_members = True
numpydoc_class_members_toctree = False

# The notebooks run at build time against the project's dataset and cohorts (the shipped
# SIMULATED one when there is no other); one that fails fails the build.
nb_execution_mode = "auto"
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_merge_streams = True

html_theme = "pydata_sphinx_theme"
html_title = "hlstudy"
html_static_path: list[str] = []
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_sidebars = {"**": ["sidebar-nav-bs"]}
html_show_sourcelink = False


def _command_reference() -> str:
    """The command-line reference: every command's ``--help``, as the parser prints it."""
    from hlstudy.cli.main import build_parser

    os.environ.setdefault("COLUMNS", "100")  # argparse wraps at the terminal's width
    lines = ["# Command-line reference", "",
             "Generated from the argument parser at build time: what `hlstudy COMMAND --help` prints.", ""]

    def walk(parser: argparse.ArgumentParser, path: list[str]) -> None:
        title = " ".join(path)
        lines.extend([f"## `{title}`", "", "```text", parser.format_help().rstrip(), "```", ""])
        for action in parser._actions:  # argparse keeps subcommands there and nowhere public
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, [*path, name])

    walk(build_parser(), ["hlstudy"])
    return "\n".join(lines)


def _write_generated(app) -> None:  # noqa: ANN001 - Sphinx's application object
    GENERATED.mkdir(exist_ok=True)
    (GENERATED / "cli.md").write_text(_command_reference(), encoding="utf-8")
    books = GENERATED / "notebooks"
    books.mkdir(exist_ok=True)
    for stale in books.glob("*.ipynb"):
        stale.unlink()
    for book in sorted((REPOSITORY / "notebooks").glob("*.ipynb")):
        shutil.copyfile(book, books / book.name)
    # notebook 6 reads R's example tables as a reader's notebook reads a CSV beside it:
    # ../tests/R/..., which from the copies is _generated/tests/R/...
    for examples in ("lme4_data", "ordinal_data"):
        target = GENERATED / "tests" / "R" / examples
        shutil.rmtree(target, ignore_errors=True)
        shutil.copytree(REPOSITORY / "tests" / "R" / examples, target)
    index = ["# Notebooks", "",
             textwrap.dedent("""\
             Walks through the Python API in the order a reader meets the study, executed when this site
             was built (against the shipped SIMULATED cohort unless the project holds real ones; each
             notebook says which). Open them yourself with `.venv/bin/jupyter lab notebooks/`."""), "",
             "```{toctree}", ":maxdepth: 1", "", *[f"{b.stem}" for b in sorted(books.glob("*.ipynb"))], "```", ""]
    (books / "index.md").write_text("\n".join(index), encoding="utf-8")


def setup(app) -> None:  # noqa: ANN001 - Sphinx's application object
    os.environ.setdefault("MPLBACKEND", "Agg")
    app.connect("builder-inited", _write_generated)
    # ```csv blocks (which GitHub colours) in the included READMEs: plain text here, not a warning
    from pygments.lexers.special import TextLexer

    app.add_lexer("csv", TextLexer)
