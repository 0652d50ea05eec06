"""``figures/report.md`` and ``figures/report.html``: the provenance of every figure and table.

The report is assembled from the files the steps wrote (``paper_comparison.csv``,
``model.json``, ``link.json``, ``learner.json``, ``power.json``) and from the project's
folders (cohorts, dataset manifest); nothing is recomputed here.  It is a list of blocks
rendered twice, to Markdown and to HTML, so the two always say the same.  It contains no
dates or durations, so it is byte-identical across runs over the same inputs.
"""

from __future__ import annotations

import html
import importlib.metadata
import json
import platform
import re
from pathlib import Path

import pandas as pd

from hlstudy.paths import ProjectPaths

Block = tuple[str, object]


# ---------------------------------------------------------------- renderers
def _md_table(frame: pd.DataFrame) -> str:
    def cell(value: object) -> str:
        return str(value).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(cell(c) for c in frame.columns) + " |",
             "| " + " | ".join("---" for _ in frame.columns) + " |"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines)


def render_markdown(blocks: list[Block]) -> str:
    """Markdown text of the blocks.

    >>> render_markdown([("h1", "Title"), ("p", "Text.")])
    '# Title\\n\\nText.\\n'
    """
    parts = []
    for kind, value in blocks:
        if kind in ("h1", "h2", "h3"):
            parts.append("#" * int(kind[1]) + " " + str(value))
        elif kind == "p":
            parts.append(str(value))
        elif kind == "banner":
            parts.append(f"> **{value}**")
        elif kind == "list":
            parts.append("\n".join(f"- {item}" for item in value))
        elif kind == "table":
            parts.append(_md_table(value))
        elif kind == "image":
            parts.append(f"![{value[1]}]({value[0]})")
    return "\n\n".join(parts) + "\n"


def _inline_html(text: str) -> str:
    escaped = html.escape(str(text))
    escaped = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", escaped)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", escaped)


STYLE = ("body{font-family:'STIX Two Text','Times New Roman',serif;max-width:60em;margin:2em auto;padding:0 1em;"
         "line-height:1.4}table{border-collapse:collapse;margin:1em 0;font-size:90%}th,td{border-bottom:1px solid "
         "#ccc;padding:2px 8px;text-align:left}th{border-bottom:2px solid #333}.banner{border:2px solid #b00020;"
         "color:#b00020;padding:.5em 1em;font-weight:bold}img{max-width:100%}code{font-size:90%}")


def render_html(blocks: list[Block], title: str) -> str:
    """A standalone HTML page of the blocks (no scripts, no external files except images)."""
    body = []
    for kind, value in blocks:
        if kind in ("h1", "h2", "h3"):
            body.append(f"<{kind}>{_inline_html(value)}</{kind}>")
        elif kind == "p":
            body.append(f"<p>{_inline_html(value)}</p>")
        elif kind == "banner":
            body.append(f'<p class="banner">{_inline_html(value)}</p>')
        elif kind == "list":
            body.append("<ul>" + "".join(f"<li>{_inline_html(item)}</li>" for item in value) + "</ul>")
        elif kind == "table":
            head = "".join(f"<th>{html.escape(str(c))}</th>" for c in value.columns)
            rows = "".join("<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in row) + "</tr>"
                           for row in value.itertuples(index=False))
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "image":
            body.append(f'<p><img src="{html.escape(value[0])}" alt="{html.escape(value[1])}"></p>')
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
            f"<style>{STYLE}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


# ---------------------------------------------------------------- content
def dependency_versions() -> pd.DataFrame:
    """Python and every runtime dependency of hlstudy with its installed version."""
    rows = [("Python", platform.python_version())]
    try:
        rows.append(("hlstudy", importlib.metadata.version("hlstudy")))
        requirements = importlib.metadata.requires("hlstudy") or []
    except importlib.metadata.PackageNotFoundError:
        requirements = []
    for requirement in requirements:
        if "extra ==" in requirement:
            continue
        name = re.split(r"[<>=!~;\[ ]", requirement, maxsplit=1)[0]
        try:
            rows.append((name, importlib.metadata.version(name)))
        except importlib.metadata.PackageNotFoundError:
            rows.append((name, "not installed"))
    return pd.DataFrame(rows, columns=["package", "version"])


def _read_json(path: Path) -> object | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _cohort_blocks(ctx) -> tuple[list[Block], bool]:
    """The cohorts of the project: which this report used, which it left out and why."""
    from hlstudy.cohorts.folders import cohort_overview
    from hlstudy.report import _files_under, sha256_file

    paths, selection = ctx.paths, ctx.selection
    used = set(selection.names) if selection else set()
    overview, problems = cohort_overview(paths)
    rows = []
    for r in overview.itertuples():
        files = [p for p in _files_under(paths.ratings / r.cohort) if p.name != ".gitignore"]
        digest = "; ".join(f"{p.name} {sha256_file(p)[:16]}" for p in files)
        if r.cohort in used:
            data, status = ("SIMULATED" if r.simulated else "real"), "used"
        else:
            data, status = ("simulated" if r.simulated else "real"), "left out"
        rows.append({"cohort": r.cohort, "data": data, "in this report": status, "raters": r.raters,
                     "ratings": r.ratings, "questionnaire": "yes" if r.questionnaire else "no", "lab": r.lab,
                     "files (sha256, first 16 hex)": digest})
    simulated = bool(len(overview)) and bool(overview[overview["cohort"].isin(used)]["simulated"].any())
    blocks: list[Block] = [("h2", "Cohorts"), ("table", pd.DataFrame(rows))]
    declared = [f"{r.cohort}: {m}" for r in overview.itertuples() if r.cohort in used
                for m in [_declared_real(paths, r.cohort)] if m]
    if declared:
        blocks.append(("list", declared))
    if problems:
        blocks.append(("p", "Folders under ratings/ that could not be read (not used): " + "; ".join(problems)))
    return blocks, simulated


def _declared_real(paths: ProjectPaths, cohort: str) -> str:
    from hlstudy.cohorts.folders import read_cohort_meta

    return read_cohort_meta(paths.ratings / cohort / "cohort.toml").declared_real


def _failed_section(record, step: str, title: str, level: str = "h3") -> list[Block] | None:
    """The section of a step that failed in this run (no numbers), or None if it did not fail."""
    if step in record.failed:
        return [(level, title), ("p", f"FAILED in this run: {record.failed[step]}. No result of the `{step}` step "
                                      "is shown, and its earlier outputs were removed.")]
    return None


def _participants_blocks(ctx, record) -> list[Block]:
    """The raters of each cohort used, as the paper reports its second study's participants."""
    from hlstudy.cohorts.describe import participants_rows

    title = "Participants"
    if "ratings" not in record.included:
        return []
    failed = _failed_section(record, "ratings", title, "h2")
    if failed:
        return failed
    rows = participants_rows(ctx.study())
    return [("h2", title),
            ("p", "Demographics from each cohort's questionnaire (the codebook's demographic items) beside the "
                  "paper's second study; an item no rater answered is said to be absent."),
            ("table", pd.DataFrame(rows))]


def _comparison_blocks(out: Path, record) -> list[Block]:
    title = "The paper's results, reproduced"
    failed = _failed_section(record, "paper", title, "h2")
    if failed:
        return failed
    path = out / "paper_comparison.csv"
    if "paper" not in record.ran or not path.is_file():
        return [("h2", title), ("p", "Not available: the `paper` step did not run.")]
    frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    frame = frame.drop(columns=[c for c in ("dataset",) if c in frame.columns])
    blocks: list[Block] = [("h2", title)]
    counts = []
    for source, group in frame.groupby("source", sort=False):
        n_match = int((group["match"] == "True").sum())
        counts.append(f"{source}: {n_match} of {len(group)} printed values match at the paper's precision")
    blocks.append(("list", counts))
    text = "Values from the dataset are a reproduction from the public files."
    if (frame["source"] == "SIMULATED cohort").any():
        text += (" Values marked SIMULATED cohort come from a simulated cohort calibrated to the paper's summary "
                 "numbers: their agreement shows the calibration, not a reproduction of the study.")
    else:
        text += " Values from a rating cohort compare this cohort's ratings with the paper's cohort."
    blocks.append(("p", text))
    shown = frame.assign(match=frame["match"].map({"True": "yes", "False": "NO"}))
    blocks.append(("table", shown.rename(columns=str.capitalize)))
    return blocks


def _model_blocks(model: dict) -> list[Block]:
    rows = [{"term": k, "estimate": f"{v['estimate']:.3f}", "SE": f"{v['se']:.3f}", "df": f"{v['df']:.1f}",
             "p (Satterthwaite)": f"{v['p']:.3g}", "p (z)": f"{v['p_z']:.3g}"} for k, v in model["fixed"].items()]
    variance = ", ".join(f"{k} {v:.2f}" for k, v in model["variance"].items())
    return [("p", f"`{model['formula']}`, REML; variance components: {variance}; n = {model['n']}."),
            ("table", pd.DataFrame(rows))]


def _baseline_blocks(baseline: dict) -> list[Block]:
    rows = [{"trajectories": f"{kind} ({v['n_fitted']} of {v['n_trajectories']} fitted)",
             "median beta": f"{v['beta_median']:.3f}", "median R^2": f"{v['r2_median']:.2f}"}
            for kind, v in baseline["data"].items()]
    rows += [{"trajectories": f"noise baseline: {v['kind'].replace('_', ' ')} ({v['n_fitted']}, seed {v['seed']})",
              "median beta": f"{v['beta_median']:.3f}", "median R^2": f"{v['r2_median']:.2f}"}
             for v in baseline["noise"]]
    return [("p", "Smoothed noise obeys a power law too (Maoz et al. 2005): the data's exponent means "
                  "something only beside the same fit on noise trajectories (same filter, same exclusions)."),
            ("table", pd.DataFrame(rows))]


def _link_blocks(link: dict) -> list[Block]:
    ranked = sorted(((name, v) for name, v in link["features"].items() if v["p"] is not None),
                    key=lambda item: item[1]["p"])
    rows = [{"feature": name, "points per SD": f"{v['estimate']:.2f}",
             "95% CI": f"[{v['ci95'][0]:.2f}, {v['ci95'][1]:.2f}]", "p": f"{v['p']:.3g}",
             "p (BH)": f"{v['p_fdr']:.3g}", "Spearman rho": f"{v['spearman_rho']:.2f}"} for name, v in ranked]
    return [("table", pd.DataFrame(rows)), ("image", ("link_forest.png", "forest plot of feature effects"))]


def _learner_blocks(learner: dict) -> list[Block]:
    s = learner["summary"]
    m, w = s["median"], s["worst"]
    return [("list", [
        f"same stroke count: {s['same_stroke_count']} of {s['n_characters']} characters",
        f"median mean |dx| {m['dx_mean_mm']:.3f} mm, |dy| {m['dy_mean_mm']:.3f} mm, "
        f"|dF| {m['dforce_mean_n']:.3f} N (the authors' code with another seed: 0.3 mm, 0.45 mm, 0.03 N)",
        f"worst: |dx| {w['dx_mean_mm']['char_id']} {w['dx_mean_mm']['value']:.2f} mm, |dy| "
        f"{w['dy_mean_mm']['char_id']} {w['dy_mean_mm']['value']:.2f} mm, |dF| {w['dforce_mean_n']['char_id']} "
        f"{w['dforce_mean_n']['value']:.3f} N",
        f"median |duration difference| {s['median_abs_duration_difference_s']:.3f} s"])]


def _power_blocks(plans: list) -> list[Block]:
    rows = [{"effect": f"{p['kind']} {p['effect']:g}" + (f" ({p['feature']})" if p["feature"] else ""),
             "raters": r["n_raters"], "power": f"{r['power']:.3f}", "MC SE": f"{r['mc_se']:.3f}"}
            for p in plans for r in p["rows"]]
    return [("table", pd.DataFrame(rows)), ("image", ("power.png", "power against raters"))]


# (step, file it wrote, section title, renderer): each section shows this run's result or says FAILED.
RESULT_SECTIONS = (
    ("model", "model.json", "Crossed mixed model", _model_blocks),
    ("features", "powerlaw_baseline.json", "Two-thirds power law against a noise baseline", _baseline_blocks),
    ("link", "link.json", "Trajectory features and human-likeness", _link_blocks),
    ("learner", "learner.json", "Retrained learner against the published trajectories", _learner_blocks),
    ("power", "power.json", "Power of the next cohort", _power_blocks),
)


def _results_blocks(out: Path, record) -> list[Block]:
    blocks: list[Block] = [("h2", "Analyses of this package")]
    for step, name, title, render in RESULT_SECTIONS:
        if step not in record.included:
            continue
        failed = _failed_section(record, step, title)
        if failed:
            blocks += failed
            continue
        payload = _read_json(out / name)
        if payload is not None:
            blocks += [("h3", title), *render(payload)]
    return blocks


def _dataset_blocks(paths: ProjectPaths) -> list[Block]:
    from hlstudy.data.fetch import SOURCE_COMMIT, SOURCE_REPOSITORY, read_manifest, verify_dataset

    result = verify_dataset(paths.demonstrations)
    manifest = read_manifest()
    table = pd.DataFrame(sorted(manifest.items()), columns=["file", "sha256"])
    return [("h2", "Dataset"),
            ("p", f"Source: `{SOURCE_REPOSITORY}` at commit `{SOURCE_COMMIT}`. Verification of the local copy "
                  f"against the {len(manifest)} SHA-256 checksums of the manifest: {result.describe()}."),
            ("table", table)]


def _steps_blocks(record) -> list[Block]:
    rows = []
    for step in record.steps:
        # A step skipped with unchanged inputs says "ok" too: the report reads the same
        # whether a result was computed now or kept (the terminal says which).
        state = f"FAILED: {record.failed[step.name]}" if step.name in record.failed else "ok"
        files = record.outputs.get(step.name, [])
        shown = ", ".join(files[:8]) + (f", ... ({len(files)} files)" if len(files) > 8 else "")
        rows.append({"step": step.name, "what": step.description, "status": state, "outputs": shown,
                     "notes": "; ".join(record.notes.get(step.name, []))})
    return [("h2", "Steps and their outputs"),
            ("p", "Each step owns the files listed beside it; a file of `figures/` that no step of this run owns "
                  "(an output of a step that failed, or of an earlier run) is removed."),
            ("table", pd.DataFrame(rows))]


def _selection_lines(ctx) -> list[str]:
    selection = ctx.selection
    if selection is None:
        return [f"Rating cohorts: none ({ctx.selection_error})."]
    lines = [f"Rating cohorts analysed: {', '.join(selection.names)}."]
    if selection.note:
        lines.append(selection.note[0].upper() + selection.note[1:] + ".")
    return lines


def build_report(ctx, record) -> list[Block]:
    """The report's blocks (see the module docstring): only results of steps that succeeded
    in this run (or were skipped with unchanged inputs)."""
    from hlstudy.learning.gmr import TOL
    from hlstudy.link import BOOTSTRAP_SEED
    from hlstudy.models.power import POWER_SEED

    paths, out = ctx.paths, ctx.out
    cohort_blocks, simulated = _cohort_blocks(ctx)
    blocks: list[Block] = [("h1", "hlstudy report")]
    if ctx.dataset.modified:
        blocks.append(("banner", f"MODIFIED DATASET: the demonstration files differ from the published dataset "
                                 f"({ctx.dataset.problems}); every result computed from them is marked and is not "
                                 "a reproduction of the paper (--allow-modified-data)."))
    if simulated:
        blocks.append(("banner", "SIMULATED DATA: at least one rating cohort in this report is simulated. Every "
                                 "number computed from ratings or questionnaires below is simulated, not measured."))
    blocks.append(("p", " ".join(_selection_lines(ctx))))
    if record.failed:
        blocks.append(("banner", f"{len(record.failed)} step(s) FAILED: {', '.join(record.failed)}; their sections "
                                 "below say why and show no numbers."))
    blocks += [("p", f"Command: `{' '.join(record.command)}`"),
               ("list", [f"seeds: bootstrap (link) {BOOTSTRAP_SEED}; power {POWER_SEED}; the simulated cohort's "
                         "seed is in its cohort.toml notes; the learner's EM start is time-binned (deterministic), "
                         f"EM tolerance {TOL:g}",
                         "figures: vector PDF and 300 dpi PNG, same names"])]
    blocks += cohort_blocks
    blocks += _participants_blocks(ctx, record)
    blocks += _comparison_blocks(out, record)
    blocks += _results_blocks(out, record)
    blocks += _steps_blocks(record)
    blocks += [("h2", "Software"), ("table", dependency_versions())]
    blocks += _dataset_blocks(paths)
    return blocks


def write_report(ctx, record) -> list[Path]:
    """Write ``report.md`` and ``report.html`` into the run's output folder."""
    blocks = build_report(ctx, record)
    return [ctx.folder.write_text("report.md", render_markdown(blocks)),
            ctx.folder.write_text("report.html", render_html(blocks, "hlstudy report"))]
