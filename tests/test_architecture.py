"""The layers run one way, read from the source (imports at any depth, including inside
functions): loaders -> tidy frames -> analyses (pure) -> figures / tables / report.

A failure here names the module and what it imports or calls; fix the layering rather than
the test.
"""

from __future__ import annotations

import ast
import importlib
import inspect
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

import pandas as pd
import pytest

import hlstudy as hl

PACKAGE = Path(hl.__file__).resolve().parent

#: Modules that compute: frames in, frames (or result objects) out, no files read or written.
ANALYSES = ("hlstudy.models", "hlstudy.kinematics", "hlstudy.learning", "hlstudy.link",
            "hlstudy.paper", "hlstudy.cohorts.describe", "hlstudy.data.summary",
            "hlstudy.provenance")
#: What an analysis may not import: the output side, and the loaders that read a project.
NOT_FOR_ANALYSES = ("hlstudy.figures", "hlstudy.outputs", "hlstudy.atomic", "hlstudy.tables",
                    "hlstudy.report", "hlstudy.cli", "hlstudy.cohorts.folders",
                    "hlstudy.cohorts.intake", "hlstudy.data.fetch")
#: Calls that read or write files (methods of paths, frames and figures, and builtins).
FILE_IO = {"open", "read_csv", "read_excel", "read_json", "read_table", "to_csv", "to_excel",
           "to_json", "to_latex", "to_markdown", "read_text", "write_text", "read_bytes",
           "write_bytes", "savefig", "mkdir", "unlink", "rmtree", "copyfile", "replace_file",
           "loadtxt", "savetxt", "save", "load"}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _imported(module: str, tree: ast.AST) -> set[str]:
    """The hlstudy modules one module imports, anywhere in its source."""
    is_package = MODULES[module].name == "__init__.py"
    found = set()
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = module.split(".") if is_package else module.split(".")[:-1]
                package = package[:len(package) - node.level + 1]
                base = ".".join(package + ([node.module] if node.module else []))
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        for name in names:
            while name and name not in MODULES and "." in name:
                name = name.rsplit(".", 1)[0]
            if name in MODULES and name != module and name != "hlstudy":
                found.add(name)
    return found


TREES = {name: ast.parse(path.read_text(), filename=str(path)) for name, path in MODULES.items()}
IMPORTS = {name: _imported(name, tree) for name, tree in TREES.items()}


def _under(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


def test_the_import_graph_has_no_cycle():
    try:
        order = list(TopologicalSorter(IMPORTS).static_order())
    except CycleError as error:
        pytest.fail(f"import cycle: {' -> '.join(error.args[1])}")
    assert set(order) >= set(MODULES) - {"hlstudy"}


def test_only_the_report_and_the_command_line_import_them():
    wrong = {m: sorted(d for d in deps if _under(d, ("hlstudy.report", "hlstudy.cli")))
             for m, deps in IMPORTS.items() if not _under(m, ("hlstudy.report", "hlstudy.cli"))}
    assert {m: d for m, d in wrong.items() if d} == {}


def test_analyses_import_no_output_and_no_project_loader():
    wrong = {m: sorted(d for d in deps if _under(d, NOT_FOR_ANALYSES))
             for m, deps in IMPORTS.items() if _under(m, ANALYSES)}
    assert {m: d for m, d in wrong.items() if d} == {}


def test_analyses_read_and_write_no_file():
    calls = {}
    for module, tree in TREES.items():
        if not _under(module, ANALYSES):
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                f = node.func
                name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
                if name in FILE_IO:
                    calls.setdefault(module, []).append(f"{name} (line {node.lineno})")
    assert calls == {}


def test_the_architecture_test_sees_a_violation():
    """The checks above are not vacuous: the parser finds real edges and real calls."""
    assert "hlstudy.models.crossed" in IMPORTS["hlstudy.models"]
    assert "hlstudy.figures.scores" in IMPORTS["hlstudy.report.steps.figures"]
    tree = ast.parse("def f(p):\n    from hlstudy.report import run_report\n    p.write_text('x')\n")
    assert "hlstudy.report" in _imported("hlstudy.link", tree)


@pytest.mark.parametrize("name", [n for n in hl.__all__ if n != "__version__"])
def test_every_public_name_resolves_documented_and_keyword_only(name):
    value = getattr(hl, name)
    assert name in dir(hl)
    doc = inspect.getdoc(value) or ""
    assert ">>>" in doc, f"hl.{name} has no example"
    if inspect.isfunction(value):
        assert value.__annotations__.get("return") is not None, f"hl.{name} has no return type"
        params = list(inspect.signature(value).parameters.values())
        # The data are positional; of the optional arguments only the one that picks the data
        # (a folder, the cohorts, the characters, a title) may be: the rest are keyword-only.
        optional = [p.name for p in params if p.kind == p.POSITIONAL_OR_KEYWORD and p.default is not p.empty]
        assert len(optional) <= 1, f"hl.{name}: options must be keyword-only ({optional})"


def test_the_namespace_is_flat_lazy_and_versioned():
    assert isinstance(hl.__version__, str) and hl.__version__
    for name, module in importlib.import_module("hlstudy")._API.items():
        assert getattr(importlib.import_module(module), name) is getattr(hl, name)
    with pytest.raises(AttributeError, match="no attribute 'no_such_function'"):
        hl.no_such_function  # noqa: B018


def test_a_users_own_frame_is_fitted_without_renaming(tmp_path):
    """The issue's call, on columns named as a user names them."""
    ratings = hl.load_ratings()
    data = pd.DataFrame({"rater": ratings["rater_key"].astype(str), "character": ratings["char_id"].astype(str),
                         "case": ratings["case"].astype(str).str.lower(), "y": ratings["score"]})
    data["case"] = data["case"].str.replace("uppercase", "upper").str.replace("lowercase", "lower")
    model = hl.mixed_model(data, dv="y", fixed=["case"], groups=("rater", "character"), reml=True)
    reference = hl.mixed_model(ratings, dv="score", fixed=["case"], groups=("rater_key", "char_id"))
    assert list(model.fixed.index) == ["(Intercept)", "caseupper"]
    assert model.fixed.loc["caseupper", "estimate"] == pytest.approx(
        reference.fixed.loc["caseUppercase", "estimate"], abs=1e-9)
    assert "REML criterion" in model.summary()


def test_the_readme_api_example_runs_on_a_users_frame():
    readme = (PACKAGE.parent / "README.md").read_text()
    block = readme.split("## The Python API", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    ratings = hl.load_ratings()
    my_ratings = pd.DataFrame({"rater": ratings["rater_key"].astype(str),
                               "character": ratings["char_id"].astype(str),
                               "case": ratings["case"].astype(str).str.replace("case", "").str.lower(),
                               "score": ratings["score"]})
    namespace = {"my_ratings": my_ratings, "print": lambda *a, **k: None}
    exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102 - the README's own example
    assert namespace["m"].fixed.loc["caseupper", "df"] == pytest.approx(50.0, abs=1e-3)
