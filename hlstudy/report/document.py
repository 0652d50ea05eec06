"""``report.md`` and ``report.html``: the provenance of every figure and table.

The report is assembled from the run's record: each step's own section (rendered by the
step from its in-memory result, or kept in the cache with its outputs), what failed, and
the project's folders (cohorts, dataset manifest); nothing is recomputed or re-read here.
It is a list of blocks rendered twice, to Markdown and to HTML, so the two always say the
same.  It holds no dates or durations, so it is byte-identical across runs over the same
inputs.
"""

from __future__ import annotations

import html
import importlib.metadata
import platform
import re
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from hlstudy.display import counted
from hlstudy.escaping import markdown_cell, markdown_text
from hlstudy.hashing import sha256_file
from hlstudy.paths import ProjectPaths
from hlstudy.report.cache import files_under
from hlstudy.report.context import Block, ReportContext, RunRecord


# ---------------------------------------------------------------- renderers
def _md_table(frame: pd.DataFrame) -> str:
    lines = ["| " + " | ".join(markdown_cell(c) for c in frame.columns) + " |",
             "| " + " | ".join("---" for _ in frame.columns) + " |"]
    lines += ["| " + " | ".join(markdown_cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines)


def render_markdown(blocks: list[Block]) -> str:
    """Markdown text of the blocks; every text as text (HTML special characters as entities,
    so a rater's answer or a ``--lab`` never becomes markup in a renderer that passes HTML).

    >>> render_markdown([("h1", "Title"), ("p", "Text.")])
    '# Title\\n\\nText.\\n'
    """
    parts = []
    for kind, value in blocks:
        if kind in ("h1", "h2", "h3"):
            parts.append("#" * int(kind[1]) + " " + markdown_text(value))
        elif kind == "p":
            parts.append(markdown_text(value))
        elif kind == "banner":
            parts.append(f"> **{markdown_text(value)}**")
        elif kind == "list":
            parts.append("\n".join(f"- {markdown_text(item)}" for item in value))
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


def _cohort_blocks(ctx) -> tuple[list[Block], bool]:
    """The cohorts of the project: which this report used, which it left out and why."""
    from hlstudy.cohorts.overview import cohort_overview

    paths, selection = ctx.paths, ctx.selection
    used = (set(selection.names) if selection else set()) | (set(ctx.forced_choice.names) if ctx.forced_choice
                                                             else set())
    overview, problems = cohort_overview(paths)
    both_kinds = bool((overview["kind"] != "rating").any())
    rows = []
    for r in overview.itertuples():
        files = [p for p in files_under(paths.ratings / r.cohort) if p.name != ".gitignore"]
        digest = "; ".join(f"{p.name} {sha256_file(p)[:16]}" for p in files)
        if r.cohort in used:
            data, status = ("SIMULATED" if r.simulated else "real"), "used"
        else:
            data, status = ("simulated" if r.simulated else "real"), "left out"
        row = {"cohort": r.cohort, "kind": r.kind, "data": data, "in this report": status, "raters": r.raters,
               "ratings": r.ratings if r.kind == "rating" else "", "answers": r.answers if r.kind != "rating" else "",
               "questionnaire": "yes" if r.questionnaire else "no",
               "lab": r.lab, "files (sha256, first 16 hex)": digest}
        if not both_kinds:  # a project of rating cohorts only: their columns alone
            del row["kind"], row["answers"]
        rows.append(row)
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


def _failed_section(record: RunRecord, step: str, title: str, level: str = "h3") -> list[Block] | None:
    """The section of a step that failed in this run (no numbers), or None if it did not fail."""
    if step in record.failed:
        return [(level, title), ("p", f"FAILED in this run: {record.failed[step]}. No result of the `{step}` step "
                                      "is shown, and its earlier outputs were removed.")]
    return None


@dataclass(frozen=True)
class Slot:
    """A place in the report that steps fill with their sections, in step order:
    ``heading`` opens it, ``missing`` stands in when no step of the run fills it."""

    name: str
    heading: tuple[Block, ...] = ()
    missing: tuple[Block, ...] = ()


SLOTS = (
    Slot("participants"),
    Slot("comparison", missing=(("h2", "The paper's results, reproduced"),
                                ("p", "Not available: the `paper` step did not run."))),
    Slot("analyses", heading=(("h2", "Analyses of this package"),)),
)


def _slot_blocks(slot: Slot, record: RunRecord) -> list[Block]:
    blocks: list[Block] = list(slot.heading)
    filled = False
    for step in record.steps:
        if step.slot != slot.name:
            continue
        failed = _failed_section(record, step.name, step.title, step.level)
        if failed:
            blocks += failed
            filled = True
        elif step.name in record.sections:
            section = record.sections[step.name]
            # A step's section starts with its own heading when it sits at the top level.
            blocks += section if step.level == "h2" else [(step.level, step.title), *section]
            filled = True
    return blocks if filled else [*slot.heading, *slot.missing]


def _dataset_blocks(paths: ProjectPaths) -> list[Block]:
    from hlstudy.data.fetch import SOURCE_COMMIT, SOURCE_REPOSITORY, read_manifest, verify_dataset

    result = verify_dataset(paths.demonstrations)
    manifest = read_manifest()
    table = pd.DataFrame(sorted(manifest.items()), columns=["file", "sha256"])
    return [("h2", "Dataset"),
            ("p", f"Source: `{SOURCE_REPOSITORY}` at commit `{SOURCE_COMMIT}`. Verification of the local copy "
                  f"against the {len(manifest)} SHA-256 checksums of the manifest: {result.summary()}."),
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
        lines = [f"Rating cohorts: none ({ctx.selection_error})."]
    else:
        lines = [f"Rating cohorts analysed: {', '.join(selection.names)}."]
        if selection.note:
            lines.append(selection.note[0].upper() + selection.note[1:] + ".")
    if ctx.forced_choice is not None:
        lines.append(f"Forced-choice cohorts analysed: {', '.join(ctx.forced_choice.names)}.")
    return lines


def command_text(argv: list[str]) -> str:
    """The command line as the report records it: shell-quoted, personal values removed, as code
    unless a backtick in it would end the code span (then as plain text, still escaped).

    >>> command_text(["hlstudy", "report", "--out", "my results"])
    "`hlstudy report --out 'my results'`"
    >>> command_text(["hlstudy", "report", "--out", "x`touch y`"])
    "hlstudy report --out 'x`touch y`'"
    """
    import shlex

    from hlstudy.cohorts.personal import redact_argument

    text = " ".join(shlex.quote(redact_argument(str(word))) for word in argv)
    return text if "`" in text else f"`{text}`"


def build_report(ctx: ReportContext, record: RunRecord) -> list[Block]:
    """The report's blocks (see the module docstring): only results of steps that succeeded
    in this run (or were skipped with unchanged inputs)."""
    from hlstudy.analyses.link import BOOTSTRAP_SEED
    from hlstudy.analyses.power import POWER_SEED
    from hlstudy.learning.gmr import TOL

    cohort_blocks, simulated = _cohort_blocks(ctx)
    blocks: list[Block] = [("h1", "hlstudy report")]
    if ctx.dataset.modified:
        blocks.append(("banner", f"MODIFIED DATASET: the demonstration files differ from the published dataset "
                                 f"({ctx.dataset.problems}); every result computed from them is marked and is not "
                                 "a reproduction of the paper (--allow-modified-data)."))
    if simulated:
        blocks.append(("banner", "SIMULATED DATA: at least one cohort in this report is simulated. Every "
                                 "number computed from ratings, answers or questionnaires below is simulated, not "
                                 "measured."))
    blocks.append(("p", " ".join(_selection_lines(ctx))))
    if record.failed:
        blocks.append(("banner", f"{counted(len(record.failed), 'step')} FAILED: {', '.join(record.failed)}; "
                                 f"their sections "
                                 "below say why and show no numbers."))
    blocks += [("p", f"Command: {command_text(record.command)}"),
               ("list", [f"seeds: bootstrap (link) {BOOTSTRAP_SEED}; power {POWER_SEED}; the simulated cohort's "
                         "seed is in its cohort.toml notes; the learner's EM start is time-binned (deterministic), "
                         f"EM tolerance {TOL:g}",
                         "figures: vector PDF and 300 dpi PNG, same names"])]
    blocks += cohort_blocks
    for slot in SLOTS:
        blocks += _slot_blocks(slot, record)
    blocks += _steps_blocks(record)
    blocks += [("h2", "Software"), ("table", dependency_versions())]
    blocks += _dataset_blocks(ctx.paths)
    return blocks


def write_report(ctx: ReportContext, record: RunRecord) -> list[Path]:
    """Write ``report.md`` and ``report.html`` into the run's output folder."""
    blocks = build_report(ctx, record)
    return [ctx.folder.write_text("report.md", render_markdown(blocks)),
            ctx.folder.write_text("report.html", render_html(blocks, "hlstudy report"))]
