"""Paper style shared by every figure: sizes, fonts, colours, the SIMULATED mark, saving.

Sizes follow the IEEE two-column layout the paper uses: a single column is 3.5 in, the
full text width 7.16 in.  Text is 8 pt STIX (a Times-like serif that ships with
matplotlib, so a figure looks the same on every machine).  Colours come from the
Okabe-Ito palette, which stays distinguishable with the common colour-vision deficiencies
while keeping the paper's coding (uppercase blue, lowercase a vermillion red).  PDFs embed TrueType
fonts (``pdf.fonttype = 42``) so journals accept them and text stays editable.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from pathlib import Path

import matplotlib as mpl
from matplotlib.figure import Figure

from hlstudy.provenance import SIMULATED_MARK

SINGLE_COLUMN_IN = 3.5
TEXT_WIDTH_IN = 7.16

CASE_COLOURS = {"Uppercase": "#0072B2", "Lowercase": "#D55E00"}  # Okabe-Ito blue, vermillion
GREY = "#9E9E9E"
GENERATED_COLOUR = "#000000"
FORCE_CMAP = "coolwarm"  # blue = low force, red = high force, as in the paper's Fig. 3
SIMULATED_TEXT = f"{SIMULATED_MARK} DATA"
SIMULATED_GID = "simulated-mark"

PAPER_RC: dict[str, object] = {
    "font.family": "serif",
    "font.serif": ["STIXGeneral"],
    "mathtext.fontset": "stix",
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "legend.fontsize": 7,
    "axes.linewidth": 0.6,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "lines.linewidth": 1.0,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "pdf.fonttype": 42,
    "ps.fonttype": 42,
    "savefig.dpi": 300,
    "figure.dpi": 100,
    "svg.hashsalt": "hlstudy",
}


class PaperFigure(Figure):
    """A matplotlib :class:`~matplotlib.figure.Figure` that shows itself in a notebook: a cell
    ending in one displays the image (no ``%matplotlib inline`` needed, no pyplot state), drawn
    in the paper style at 150 dpi.

    >>> fig = PaperFigure(figsize=(1, 1)); _ = fig.add_subplot().plot([0, 1])
    >>> fig._repr_png_()[:8]
    b'\\x89PNG\\r\\n\\x1a\\n'
    """

    def _repr_png_(self) -> bytes:
        import io

        buffer = io.BytesIO()
        with paper_style():
            self.savefig(buffer, format="png", dpi=150)
        return buffer.getvalue()


@contextlib.contextmanager
def paper_style() -> Iterator[None]:
    """Context in which figures are drawn in the paper style (restores rcParams after).

    >>> with paper_style():
    ...     mpl.rcParams["font.size"]
    8.0
    """
    with mpl.rc_context(PAPER_RC):
        yield


def mark_simulated(fig: Figure, simulated: bool) -> None:
    """Stamp ``SIMULATED DATA`` in the top-right corner of a figure built on simulated ratings.

    >>> from matplotlib.figure import Figure
    >>> fig = Figure(); mark_simulated(fig, True); fig.get_suptitle()
    'SIMULATED DATA'
    """
    if not simulated:
        return
    # A suptitle, so that constrained layout keeps room for it above the axes.
    fig.suptitle(SIMULATED_TEXT, x=0.995, ha="right", fontsize=7, fontweight="bold",
                 color="#B00020", gid=SIMULATED_GID,
                 bbox={"boxstyle": "round,pad=0.25", "facecolor": "white", "edgecolor": "#B00020",
                       "linewidth": 0.6})


def save_figure(fig: Figure, out, stem: str) -> list[Path]:
    """Write ``<stem>.pdf`` (vector) and ``<stem>.png`` (300 dpi) atomically into ``out`` (a
    path or an :class:`hlstudy.outputs.OutputFolder`) and return both paths.

    Time stamps and software strings are left out of the files so that the same figure
    gives the same bytes on every run.  A figure marked SIMULATED also says so in the PDF's
    Subject and the PNG's Description; on a modified dataset the figure is stamped
    MODIFIED DATASET as well.

    >>> import tempfile
    >>> [p.name for p in save_figure(Figure(), tempfile.mkdtemp(), "empty")]
    ['empty.pdf', 'empty.png']
    """
    import io

    from hlstudy.outputs import MODIFIED_MARK, OutputFolder

    folder = OutputFolder.of(out)
    pdf_meta: dict[str, str | None] = {"CreationDate": None, "Producer": None, "Creator": None}
    png_meta: dict[str, str | None] = {"Software": None}
    marks = []
    if is_marked_simulated(fig):
        marks.append(SIMULATED_TEXT)
    if folder.modified_dataset:
        fig.text(0.005, 0.995, MODIFIED_MARK, ha="left", va="top", fontsize=7, fontweight="bold",
                 color="#B00020", gid="modified-dataset-mark")
        marks.append(MODIFIED_MARK)
    if marks:
        # The marks travel in the files' metadata too, so they survive cropping the image.
        pdf_meta["Subject"] = png_meta["Description"] = "; ".join(marks)
    labels = figure_labels(fig)
    if labels:
        # What the figure shows, readable without rendering it (and checked by the tests).
        pdf_meta["Keywords"] = " | ".join(labels)
    written = []
    with paper_style():
        for suffix, meta in (("pdf", pdf_meta), ("png", png_meta)):
            buffer = io.BytesIO()
            fig.savefig(buffer, format=suffix, metadata=meta)
            written.append(folder.write_bytes(f"{stem}.{suffix}", buffer.getvalue()))
    return written


def _draw_and_save(job: tuple) -> list[Path]:
    stem, draw, args, out = job
    return save_figure(draw(*args), out, stem)


def save_figures(figures: list[tuple[str, Callable[..., Figure], tuple]], out, jobs: int = 1) -> list[Path]:
    """:func:`save_figure` of ``draw(*args)`` for each ``(stem, draw, args)``, drawn in ``jobs``
    worker processes when more than one (``draw`` a module-level function; a figure's bytes
    do not depend on where it is drawn); the files in the figures' order.

    >>> import tempfile
    >>> [p.name for p in save_figures([("a", Figure, ()), ("b", Figure, ())], tempfile.mkdtemp(), jobs=2)]
    ['a.pdf', 'a.png', 'b.pdf', 'b.png']
    """
    from hlstudy.parallel import map_in_order

    drawn = map_in_order(_draw_and_save, [(stem, draw, args, out) for stem, draw, args in figures], jobs)
    return [path for files in drawn for path in files]


def figure_labels(fig: Figure) -> list[str]:
    """The axis labels and titles of a figure's axes, in drawing order (empty ones left out).

    >>> fig = Figure(); ax = fig.add_subplot(); _ = ax.set_xlabel("Character"); _ = ax.set_ylabel("Score")
    >>> figure_labels(fig)
    ['Character', 'Score']
    """
    labels = []
    for ax in fig.axes:
        z = ax.get_zlabel() if hasattr(ax, "get_zlabel") else ""  # 3-D axes
        for text in (ax.get_title(), ax.get_xlabel(), ax.get_ylabel(), z):
            if text.strip():
                labels.append(" ".join(text.split()))
    return labels


def is_marked_simulated(fig: Figure) -> bool:
    """True if :func:`mark_simulated` stamped the figure.

    >>> fig = Figure(); mark_simulated(fig, True); is_marked_simulated(fig), is_marked_simulated(Figure())
    (True, False)
    """
    return bool(fig.findobj(lambda artist: artist.get_gid() == SIMULATED_GID))
