"""The layers run one way, read from the source (imports at any depth, including inside
functions):

    ground floor -> data / cohorts -> models -> analyses -> products / figures -> report -> cli

A module imports its own layer and the layers below it, never one above.  A failure here
names the module and what it imports or calls; fix the layering rather than the test.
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

#: The layers, lowest first: each a name and the modules (or packages) it holds.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("ground floor", ("hlstudy.errors", "hlstudy.paths", "hlstudy.characters", "hlstudy.hashing", "hlstudy.atomic",
                      "hlstudy.display",
                      "hlstudy.containment",
                      "hlstudy.parallel", "hlstudy.provenance", "hlstudy.paper", "hlstudy.scale", "hlstudy.results",
                      "hlstudy.escaping", "hlstudy.library_warnings")),
    ("data", ("hlstudy.data", "hlstudy.cohorts")),
    ("models", ("hlstudy.models", "hlstudy.kinematics", "hlstudy.learning")),
    ("analyses", ("hlstudy.analyses",)),
    ("products", ("hlstudy.products", "hlstudy.figures", "hlstudy.tables", "hlstudy.outputs", "hlstudy.stimuli",
                  "hlstudy.experiment")),
    ("report", ("hlstudy.report",)),
    ("cli", ("hlstudy.cli",)),
)
#: Modules that compute: frames in, frames (or result objects) out, no files read or written.
ANALYSES = ("hlstudy.models", "hlstudy.kinematics", "hlstudy.learning", "hlstudy.analyses", "hlstudy.paper",
            "hlstudy.provenance", "hlstudy.scale", "hlstudy.results")
#: What an analysis may not import: the loaders that read a project (the output side is above it).
NOT_FOR_ANALYSES = ("hlstudy.cohorts.folders", "hlstudy.cohorts.intake", "hlstudy.data.fetch")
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


def layer_of(module: str) -> int:
    """The index of the layer that holds ``module``."""
    for index, (_, members) in enumerate(LAYERS):
        if _under(module, members):
            return index
    raise AssertionError(f"{module} is in no layer: add it to LAYERS (and to README's layout)")


def test_every_module_has_a_layer():
    assert [m for m in MODULES if m != "hlstudy" and not any(_under(m, ms) for _, ms in LAYERS)] == []


def test_imports_run_down_the_layers_only():
    wrong = {m: sorted(f"{d} ({LAYERS[layer_of(d)][0]})" for d in deps if layer_of(d) > layer_of(m))
             for m, deps in IMPORTS.items() if m != "hlstudy"}
    assert {m: d for m, d in wrong.items() if d} == {}


def test_only_the_report_command_imports_the_report():
    """The CLI computes through the products; its ``report`` handler alone runs the report."""
    found = []
    for module, tree in TREES.items():
        if not _under(module, ("hlstudy.cli",)):
            continue
        for function in ast.walk(tree):
            if not isinstance(function, ast.FunctionDef):
                continue
            inner = ast.Module(body=function.body, type_ignores=[])
            if any(_under(d, ("hlstudy.report",)) for d in _imported(module, inner)):
                found.append(f"{module}.{function.name}")
        top = ast.Module(body=[n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)], type_ignores=[])
        if any(_under(d, ("hlstudy.report",)) for d in _imported(module, top)):
            found.append(module)
    assert found == ["hlstudy.cli.output.report"]


def test_init_files_only_re_export():
    """``__init__.py``: a docstring, imports and ``__all__`` (the root keeps its lazy ``_API``)."""
    logic = {}
    for module, path in MODULES.items():
        if path.name != "__init__.py" or module == "hlstudy":
            continue
        for node in TREES[module].body:
            allowed = (isinstance(node, ast.Import | ast.ImportFrom)
                       or (isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant))
                       or (isinstance(node, ast.Assign) and [getattr(t, "id", "") for t in node.targets] == ["__all__"])
                       or (isinstance(node, ast.AnnAssign) and getattr(node.target, "id", "") == "__all__"))
            if not allowed:
                logic.setdefault(module, []).append(f"line {node.lineno}: {type(node).__name__}")
    assert logic == {}


def test_no_private_name_is_imported_from_another_module():
    found = []
    for module, tree in TREES.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("hlstudy"):
                found += [f"{module}: {node.module}.{a.name}" for a in node.names
                          if a.name.startswith("_") and not a.name.startswith("__")]
    assert found == []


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
    assert "hlstudy.models.lmer" in IMPORTS["hlstudy.models.mixed"]
    assert "hlstudy.figures.style" in IMPORTS["hlstudy.products.figures"]
    tree = ast.parse("def f(p):\n    from hlstudy.report import run_report\n    p.write_text('x')\n")
    assert "hlstudy.report" in _imported("hlstudy.analyses.link", tree)
    assert layer_of("hlstudy.report") > layer_of("hlstudy.analyses.link")  # the edge above breaks the rule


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
        optional = [p.name for p in params if p.kind == p.POSITIONAL_OR_KEYWORD and p.default is not p.empty
                    and p.name not in DATA_LIKE_OPTIONS.get(name, ())]
        assert len(optional) <= 1, f"hl.{name}: options must be keyword-only ({optional})"


#: Optional arguments that describe the data themselves and stay positional: add_cohort's slider
#: range (given for most exports, read from the export when it records one).
DATA_LIKE_OPTIONS = {"add_cohort": ("raw_min", "raw_max")}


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


def test_the_docs_api_example_runs_on_a_users_frame():
    readme = (PACKAGE.parent / "docs" / "models.md").read_text()
    block = readme.split("## Using the API", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    ratings = hl.load_ratings()
    my_ratings = pd.DataFrame({"rater": ratings["rater_key"].astype(str),
                               "character": ratings["char_id"].astype(str),
                               "case": ratings["case"].astype(str).str.replace("case", "").str.lower(),
                               "score": ratings["score"]})
    namespace = {"my_ratings": my_ratings, "print": lambda *a, **k: None}
    exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102 - the README's own example
    assert namespace["m"].fixed.loc["caseupper", "df"] == pytest.approx(50.0, abs=1e-3)


NEW_PRODUCT = '''"""Mean rating per case (a capability: the command and the report step both call it)."""

from pathlib import Path

import pandas as pd

from hlstudy.analyses.describe import describe_ratings
from hlstudy.outputs import OutputFolder


def write_case_means(ratings: pd.DataFrame, folder: OutputFolder) -> tuple[list[Path], list]:
    """Write ``case_means.csv``; returns the files and a report section."""
    table = describe_ratings(ratings).by_case.reset_index()
    return [folder.write_csv("case_means.csv", table, index=False)], [("table", table)]
'''
NEW_COMMAND = '''"""``hlstudy case-means``."""

from hlstudy.cli.options import add_cohort_options, add_output_options, output_folder, print_written, study

COMMANDS = {"case-means": "mean rating per case"}


def add_case_means(c):
    p = c.add("case-means", case_means, "hlstudy case-means --out results/")
    add_cohort_options(p, json_option=False)
    add_output_options(p)


def case_means(args, paths):
    from hlstudy.products.case_means import write_case_means

    print_written(write_case_means(study(args, paths).ratings, output_folder(args, paths))[0])
    return 0


PARSERS = {"case-means": add_case_means}
'''
NEW_STEP = '''

from hlstudy.products.case_means import write_case_means  # noqa: E402
from hlstudy.report.context import StepOutput, cohort_inputs  # noqa: E402


def _case_means(ctx):
    files, section = write_case_means(ctx.study().ratings, ctx.folder)
    return StepOutput(files, section=section)


STEPS += (Step("case-means", "mean rating per case", _case_means, cohort_inputs, title="Ratings per case",
               slot="analyses"),)
'''


@pytest.mark.slow
def test_a_new_command_and_report_step_touch_three_files(tmp_path, dataset_dir):
    """A capability (one module), its command (one module, found by the registry) and its
    report step (an entry in the plan): three files, and both callers write the same table."""
    import os
    import shutil
    import subprocess
    import sys

    from conftest import copy_shipped

    package = tmp_path / "src" / "hlstudy"
    shutil.copytree(PACKAGE, package, ignore=shutil.ignore_patterns("__pycache__"))
    (package / "products" / "case_means.py").write_text(NEW_PRODUCT)
    (package / "cli" / "case_means.py").write_text(NEW_COMMAND)
    with (package / "report" / "plan.py").open("a") as plan:
        plan.write(NEW_STEP)
    changed = sorted(str(p.relative_to(package)) for p in package.rglob("*.py")
                     if not (PACKAGE / p.relative_to(package)).is_file()
                     or (PACKAGE / p.relative_to(package)).read_bytes() != p.read_bytes())
    assert changed == ["cli/case_means.py", "products/case_means.py", "report/plan.py"]

    project = copy_shipped(tmp_path / "project")
    (project / "demonstrations").symlink_to(dataset_dir.resolve(), target_is_directory=True)
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "src"), "MPLBACKEND": "Agg"}
    run = subprocess.run([sys.executable, "-m", "hlstudy.cli", "--root", str(project), "case-means", "--out",
                          str(project / "cli-out")], capture_output=True, text=True, env=env, timeout=300,
                         cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    listed = subprocess.run([sys.executable, "-m", "hlstudy.cli", "--help"], capture_output=True, text=True, env=env,
                            cwd=tmp_path)
    assert "case-means" in listed.stdout and "mean rating per case" in listed.stdout
    script = ("import sys; import hlstudy; assert hlstudy.__file__.startswith(sys.argv[1]), hlstudy.__file__\n"
              "from hlstudy.paths import ProjectPaths; from hlstudy.report import run_report\n"
              "from hlstudy.report.plan import STEPS\n"
              "steps = tuple(s for s in STEPS if s.name == 'case-means')\n"
              "raise SystemExit(run_report(ProjectPaths.at(sys.argv[2]), ProjectPaths.at(sys.argv[2]).root / 'rep',"
              " steps=steps, argv=['hlstudy', 'report']))")
    report = subprocess.run([sys.executable, "-c", script, str(package), str(project)], capture_output=True,
                            text=True, env=env, timeout=300, cwd=tmp_path)
    assert report.returncode == 0, report.stderr
    assert (project / "cli-out" / "case_means.csv").read_bytes() == (project / "rep" / "case_means.csv").read_bytes()
    assert "Ratings per case" in (project / "rep" / "report.md").read_text()


def test_every_result_shares_one_interface():
    """Models and analyses return :class:`hlstudy.results.Result`: ``to_dict()`` JSON-ready,
    ``summary()`` text, whichever engine fitted them."""
    import json

    from hlstudy.analyses.describe import RatingsDescription
    from hlstudy.analyses.link import LinkResult
    from hlstudy.analyses.power import PowerResult
    from hlstudy.analyses.rating_model import ModelResult
    from hlstudy.cohorts.folders import AddReport
    from hlstudy.data.fetch import VerifyResult
    from hlstudy.learning import DemonstrationChoice, LearnedCharacter
    from hlstudy.models import MixedFit
    from hlstudy.models.clmm import CumulativeLinkMixedFit
    from hlstudy.models.lmer import LinearMixedFit
    from hlstudy.models.ordbeta import OrderedBetaMixedFit
    from hlstudy.results import Result

    classes = (LinearMixedFit, OrderedBetaMixedFit, CumulativeLinkMixedFit, ModelResult, PowerResult, LinkResult,
               RatingsDescription, DemonstrationChoice, LearnedCharacter, AddReport, VerifyResult)
    assert all(issubclass(c, MixedFit) for c in classes[:3])
    assert [c.__name__ for c in classes if not issubclass(c, Result) or c.to_dict is Result.to_dict] == []
    ratings = hl.load_ratings()
    gaussian = hl.mixed_model(ratings, dv="score", fixed=["case"], groups=("rater_key", "char_id"))
    ordbeta = hl.mixed_model(ratings, dv="score", fixed=["case"], groups=("rater_key", "char_id"), family="ordbeta")
    for result in (gaussian, ordbeta, hl.fit_rating_model(ratings), hl.describe_ratings(ratings),
                   hl.verify_dataset()):
        text = json.dumps(result.to_dict(), allow_nan=True)
        assert json.loads(text) and isinstance(result.summary(), str) and result.summary()
    assert gaussian.to_dict()["fixed"]["caseUppercase"]["df"] == pytest.approx(50.0, abs=1e-3)
    assert gaussian.to_dict()["simulated"] is True and ordbeta.to_dict()["simulated"] is True
