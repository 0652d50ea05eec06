"""Checks every figure test applies: no two pieces of text run into each other (tick labels,
titles, annotations, measured with matplotlib's own text extents after a draw), and every
marker style a panel uses to say something has an entry in a legend."""

from __future__ import annotations

from itertools import combinations

from matplotlib.collections import PathCollection
from matplotlib.lines import Line2D
from matplotlib.text import Text

#: Texts drawn as data (a glyph scatter's characters): checked by their own test, with tolerance.
DATA_TEXT_GIDS = ("glyph:",)


def _drawn_ticklabels(labels: list[Text], limits: tuple[float, float], axis: int) -> list[Text]:
    """The labels of ticks inside the view limits (matplotlib keeps, but does not draw, the others)."""
    low, high = sorted(limits)
    eps = 1e-9 * max(1.0, abs(high - low))
    return [t for t in labels if low - eps <= t.get_position()[axis] <= high + eps]


def _texts(fig) -> list[Text]:
    found = []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        found += _drawn_ticklabels(ax.get_xticklabels(), ax.get_xlim(), 0)
        found += _drawn_ticklabels(ax.get_yticklabels(), ax.get_ylim(), 1)
        found += [t for t in ax.texts if not str(t.get_gid() or "").startswith(DATA_TEXT_GIDS)]
        found += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
    found += list(fig.texts)
    return [t for t in found if t.get_visible() and t.get_text().strip()]


def renderer_of(fig):
    """The figure drawn once by Agg (a ``Figure()`` made without pyplot has no canvas that draws)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def overlapping_texts(fig, pad_px: float = 0.5) -> list[tuple[str, str]]:
    """Pairs of visible texts whose boxes (drawn extents, shrunk by ``pad_px``) intersect."""
    renderer = renderer_of(fig)
    boxes = []
    for text in _texts(fig):
        box = text.get_window_extent(renderer)
        # tick labels of ticks outside the view limits exist but are not drawn (far off the figure)
        if box.width > 0 and box.height > 0 and box.overlaps(fig.bbox):
            boxes.append((text.get_text(), box.expanded(1, 1).padded(-pad_px)))
    return [(a, b) for (a, box_a), (b, box_b) in combinations(boxes, 2) if box_a.overlaps(box_b)]


def _filled(collection: PathCollection) -> bool:
    """True if a scatter's markers are filled (not white or transparent inside)."""
    faces = collection.get_facecolors()
    return bool(len(faces)) and not all(tuple(f) in ((1, 1, 1, 1), (0, 0, 0, 0)) for f in faces)


def _marker_styles(ax) -> set[tuple[str, bool]]:
    styles = set()
    for line in ax.get_lines():
        marker = line.get_marker()
        if line.get_visible() and marker not in (None, "", "None", " ") and len(line.get_xdata()):
            styles.add((str(marker), line.get_markerfacecolor() not in ("none", "white", (1, 1, 1, 1))))
    for collection in ax.collections:
        if isinstance(collection, PathCollection) and collection.get_visible() and len(collection.get_offsets()):
            styles.add(("o", _filled(collection)))  # a scatter's points: circles
    return styles


def _legend_styles(fig) -> set[tuple[str, bool]]:
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    styles = set()
    for legend in legends:
        for handle in legend.legend_handles:
            if isinstance(handle, Line2D):
                styles.add((str(handle.get_marker()), handle.get_markerfacecolor() not in ("none", "white")))
            elif isinstance(handle, PathCollection):
                styles.add(("o", _filled(handle)))
    return styles


def markers_without_legend(fig) -> list[tuple[str, bool]]:
    """Marker styles (marker, filled) of a panel that uses more than one, missing from every legend."""
    legend = _legend_styles(fig)
    missing = []
    for ax in fig.axes:
        styles = _marker_styles(ax)
        if len(styles) > 1:
            missing += sorted(s for s in styles if s not in legend)
    return missing


def assert_readable(fig) -> None:
    """No overlapping texts, no unexplained marker style."""
    overlaps = overlapping_texts(fig)
    assert overlaps == [], overlaps[:5]
    missing = markers_without_legend(fig)
    assert missing == [], missing
