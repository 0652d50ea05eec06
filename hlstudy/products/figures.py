"""The named figures behind ``hlstudy figure NAME`` and the report's ``figures`` step.

The drawing functions (:mod:`hlstudy.figures`) are pure: frames in, a matplotlib figure
out.  The registry entries here are the I/O edge: they load what a figure needs from a
project's folders (and retrain the learner for Fig. 4) and name the files.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from matplotlib.figure import Figure

from hlstudy.characters import parse_character
from hlstudy.errors import HlstudyError
from hlstudy.figures.style import save_figure
from hlstudy.paper import FIG3_PARTICIPANT, FIG3_REPETITION
from hlstudy.paths import ProjectPaths

Rendered = list[tuple[str, Figure]]


@dataclass(frozen=True)
class FigureRequest:
    """What a user asked for: a character (None = the figure's default), cohorts (None = the
    default selection), whether to combine simulated and real cohorts, and for the
    demonstration figure which recording."""

    char_id: str | None = None
    cohorts: list[str] | None = None
    participant: int = FIG3_PARTICIPANT
    repetition: int = FIG3_REPETITION
    allow_mixed: bool = False


@dataclass(frozen=True)
class FigureSpec:
    """One named figure: ``build(paths, request)`` returns ``[(file stem, Figure)]``."""

    name: str
    description: str
    build: Callable[[ProjectPaths, FigureRequest], Rendered]
    default_char: str | None = None
    needs_questionnaire: bool = False
    reads_dataset: bool = False


def _study(paths: ProjectPaths, request: FigureRequest):
    from hlstudy.cohorts import load_study

    return load_study(paths, request.cohorts, request.allow_mixed)


def _boxplot(paths: ProjectPaths, request: FigureRequest) -> Rendered:
    from hlstudy.figures.scores import boxplot_figure

    return [("fig6_boxplot", boxplot_figure(_study(paths, request).ratings))]


def _cases(paths: ProjectPaths, request: FigureRequest) -> Rendered:
    from hlstudy.figures.scores import cases_figure

    return [("scores_by_case", cases_figure(_study(paths, request).ratings))]


def _likert(paths: ProjectPaths, request: FigureRequest) -> Rendered:
    from hlstudy.figures.likert import likert_figure

    study = _study(paths, request)
    if not len(study.likert):
        raise HlstudyError(f"no questionnaire responses for {', '.join(study.cohorts)}")
    return [("likert_items", likert_figure(study.likert, study.codebook))]


def _demonstration(paths: ProjectPaths, request: FigureRequest) -> Rendered:
    from hlstudy.data.demonstrations import read_demonstration_file
    from hlstudy.figures.trajectories import character_title, demonstration_figure

    char_id = request.char_id or "B_Uppercase"
    participant, repetition = request.participant, request.repetition
    demos = read_demonstration_file(paths.human_file(char_id))
    one = demos[(demos["participant"] == participant) & (demos["repetition"] == repetition)]
    if one.empty:
        raise HlstudyError(f"{char_id} has no trajectory of participant {participant}, repetition {repetition}")
    title = character_title(char_id, f"participant {participant}, repetition {repetition}")
    return [(f"fig3_demonstration_{char_id}", demonstration_figure(one, title))]


def _generated(paths: ProjectPaths, request: FigureRequest) -> Rendered:
    from hlstudy.data.demonstrations import read_demonstration_file
    from hlstudy.data.generated import read_generated_file
    from hlstudy.figures.trajectories import character_title, generated_figure
    from hlstudy.learning import learn_character

    char_id = request.char_id or "E_Uppercase"
    learned = learn_character(read_demonstration_file(paths.human_file(char_id)))
    published = read_generated_file(paths.generated_file(char_id))
    figure = generated_figure(learned.tidy_trajectory(), learned.training_frame(),
                              character_title(char_id, "retrained by hlstudy"), reference=published)
    return [(f"fig4_generated_{char_id}", figure)]


def _output(paths: ProjectPaths, request: FigureRequest) -> Rendered:
    from hlstudy.data.generated import read_generated_file
    from hlstudy.figures.trajectories import character_title, output_figure

    char_id = request.char_id or "E_Uppercase"
    generated = read_generated_file(paths.generated_file(char_id))
    return [(f"fig5_output_{char_id}", output_figure(generated, character_title(char_id, "100 Hz output")))]


FIGURES: dict[str, FigureSpec] = {spec.name: spec for spec in (
    FigureSpec("boxplot", "Fig. 6: scores of all 52 characters (box + raw points)", _boxplot),
    FigureSpec("demonstration", "Fig. 3: a human trajectory, force as colour, 2-D and 3-D",
               _demonstration, "B_Uppercase", reads_dataset=True),
    FigureSpec("generated", "Fig. 4: generated trajectory over its training demonstrations",
               _generated, "E_Uppercase", reads_dataset=True),
    FigureSpec("output", "Fig. 5: 100 Hz output trajectory, pen-up samples grey", _output, "E_Uppercase",
               reads_dataset=True),
    FigureSpec("likert", "Tables III-IV: Likert items as diverging stacked bars", _likert, needs_questionnaire=True),
    FigureSpec("cases", "scores per case as a raincloud", _cases),
)}


def render_figure(name: str, paths: ProjectPaths, out, request: FigureRequest | None = None) -> list[Path]:
    """Build the named figure and write it as PDF and PNG into ``out`` (a folder or an
    :class:`~hlstudy.outputs.OutputFolder`); returns the files.

    >>> import tempfile
    >>> [p.name for p in render_figure("cases", ProjectPaths.discover(), tempfile.mkdtemp())]
    ['scores_by_case.pdf', 'scores_by_case.png']
    """
    if name not in FIGURES:
        raise HlstudyError(f"unknown figure {name!r}; choose one of {', '.join(FIGURES)}")
    request = request or FigureRequest()
    if request.char_id is not None:
        request = replace(request, char_id=parse_character(request.char_id))
    written: list[Path] = []
    for stem, fig in FIGURES[name].build(paths, request):
        written += save_figure(fig, out, stem)
    return written
