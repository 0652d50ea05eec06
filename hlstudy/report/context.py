"""What the steps of one report run share, and what the run did."""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hlstudy.cohorts.folders import CohortSelection
from hlstudy.data.fetch import DatasetState
from hlstudy.errors import HlstudyError
from hlstudy.outputs import OutputFolder
from hlstudy.paths import ProjectPaths

Block = tuple[str, object]  # ("h2", "Title"), ("p", "text"), ("table", DataFrame), ("list", [..]), ...


@dataclass
class ReportContext:
    """The folders, the output folder (where every file is written, see
    :class:`hlstudy.outputs.OutputFolder`), the dataset's state and the cohort selection
    (the same for every step; see :func:`hlstudy.cohorts.folders.select_cohorts`);
    ``progress``: whether the steps show progress bars (on a terminal, not in a side process)."""

    paths: ProjectPaths
    out: Path
    selection: CohortSelection | None
    selection_error: str = ""
    folder: OutputFolder | None = None
    dataset: DatasetState = field(default_factory=DatasetState)
    progress: bool = field(default_factory=lambda: sys.stderr.isatty())
    forced_choice: CohortSelection | None = None  # the forced-choice cohorts, analysed by their own step
    forced_choice_note: str = ""  # why there are none
    _study: object | None = None
    _loaded: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.folder is None:
            self.folder = OutputFolder(self.out)

    def study(self):
        """The selected cohorts' ratings and questionnaires (loaded once per run)."""
        from hlstudy.cohorts import load_study

        if self.selection is None:
            raise HlstudyError(self.selection_error or "no cohorts")
        if self._study is None:
            self._study = load_study(self.paths, list(self.selection.names), self.selection.allow_mixed)
        return self._study

    def once(self, key: str, compute: Callable[[], object]) -> object:
        """A value several steps need (the human features), computed once per run."""
        if key not in self._loaded:
            self._loaded[key] = compute()
        return self._loaded[key]

    def demonstrations(self) -> pd.DataFrame:
        """The human demonstrations (loaded once per run)."""
        from hlstudy.data import load_demonstrations

        return self.once("demonstrations", lambda: load_demonstrations(self.paths.human))

    def generated(self) -> pd.DataFrame:
        """The published generated trajectories (loaded once per run)."""
        from hlstudy.data import load_generated

        return self.once("generated", lambda: load_generated(self.paths.generated))


@dataclass
class StepOutput:
    """What a step did: the files it wrote, what the reader must know (skipped outputs,
    reduced models), and its section of the report, rendered from its own result."""

    files: list[Path]
    notes: list[str] = field(default_factory=list)
    section: list[Block] = field(default_factory=list)


@dataclass(frozen=True)
class Step:
    """One report step: ``run(ctx)`` computes, writes the files it owns and renders its
    section; ``inputs(ctx)`` names the files and folders it reads and the settings (strings)
    that change its result.  ``title``/``slot``: where its section goes and how it is
    headed when the step fails (``slot`` None: the step has no section).  ``side``: the step
    shares nothing computed in memory with the other steps, so the report may run it, in
    order with the other side steps, in a second process while the others run (the same
    files either way); the side steps are chosen so that both processes end about together
    (the one-process steps and the figures beside features, link and the learner)."""

    name: str
    description: str
    run: Callable[[ReportContext], StepOutput]
    inputs: Callable[[ReportContext], list[Path | str]]
    title: str = ""
    slot: str | None = None
    level: str = "h3"
    side: bool = False


@dataclass
class RunRecord:
    """What one report run did: per step its outputs, notes and section, which failed (and
    why), which were skipped with unchanged inputs."""

    steps: tuple
    command: list[str]
    outputs: dict[str, list[str]] = field(default_factory=dict)
    notes: dict[str, list[str]] = field(default_factory=dict)
    sections: dict[str, list[Block]] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    skipped: set[str] = field(default_factory=set)

    @property
    def ran(self) -> set[str]:
        """Steps of this run that produced (or kept) their outputs."""
        return self.included - set(self.failed)

    @property
    def included(self) -> set[str]:
        """Every step of this run, failed or not."""
        return {s.name for s in self.steps}


def blocks_to_json(blocks: list[Block]) -> list:
    """A section as JSON (tables as columns and rows of text), to keep it in the cache."""
    out = []
    for kind, value in blocks:
        if isinstance(value, pd.DataFrame):
            value = {"columns": [str(c) for c in value.columns],
                     "rows": [[str(v) for v in row] for row in value.itertuples(index=False)]}
        out.append([kind, value])
    return out


def blocks_from_json(items: list) -> list[Block]:
    """:func:`blocks_to_json` read back."""
    blocks: list[Block] = []
    for kind, value in items:
        if kind == "table":
            value = pd.DataFrame(value["rows"], columns=value["columns"])
        elif kind == "image":
            value = tuple(value)
        blocks.append((kind, value))
    return blocks


def cohort_inputs(ctx: ReportContext) -> list[Path | str]:
    """What a step reading ratings depends on: the selection, the codebook, the cohort folders."""
    if ctx.selection is None:
        return [f"no cohorts: {ctx.selection_error}"]
    names = ", ".join(ctx.selection.names)
    return [f"cohorts: {names}; allow_mixed: {ctx.selection.allow_mixed}", ctx.paths.codebook,
            *[ctx.paths.ratings / n for n in ctx.selection.names]]


def forced_choice_inputs(ctx: ReportContext) -> list[Path | str]:
    """What the forced-choice step depends on: its selection, its cohort folders, the trajectories."""
    if ctx.forced_choice is None:
        return [f"no forced-choice cohorts: {ctx.forced_choice_note}"]
    return [f"forced-choice cohorts: {', '.join(ctx.forced_choice.names)}", *dataset_inputs(ctx),
            *[ctx.paths.ratings / n for n in ctx.forced_choice.names]]


def dataset_inputs(ctx: ReportContext) -> list[Path | str]:
    """What a step reading the trajectories depends on."""
    return [ctx.paths.human, ctx.paths.generated]


def all_inputs(ctx: ReportContext) -> list[Path | str]:
    """Trajectories and ratings."""
    return [*dataset_inputs(ctx), *cohort_inputs(ctx)]
