"""Trajectory figures: a human recording (Fig. 3), a generated trajectory with its training
demonstrations (Fig. 4) and the 100 Hz output trajectory with its pen-up samples (Fig. 5).

Each figure has a top-down x-y view (equal axes, mm) above a 3-D view with time (s) as
the third axis, as in the paper.  Inputs are tidy trajectory frames (columns ``x_mm``,
``y_mm``, ``force_n``, ``t_s``; a ``contact`` column for generated trajectories).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from hlstudy.characters import get_character
from hlstudy.data.demonstrations import TRAJECTORY_KEYS, continuous_time
from hlstudy.figures.style import FORCE_CMAP, GENERATED_COLOUR, GREY, SINGLE_COLUMN_IN, PaperFigure, paper_style
from hlstudy.kinematics.strokes import add_stroke_column, human_stroke_index

FORCE_LABEL = "Force (N)"
REFERENCE_COLOUR = "#0072B2"
TUBE_COLOUR = "#56B4E9"


def _trajectory_axes(fig: Figure):
    grid = fig.add_gridspec(2, 1, height_ratios=[1.0, 1.25])
    top = fig.add_subplot(grid[0])
    view = fig.add_subplot(grid[1], projection="3d")
    top.set_xlabel("x (mm)")
    top.set_ylabel("y (mm)")
    top.set_aspect("equal", adjustable="box")   # the panel fits the letter: no empty half beside it
    view.set_xlabel("x (mm)", labelpad=-6)
    view.set_ylabel("y (mm)", labelpad=-6)
    view.set_zlabel("Time (s)", labelpad=-3)
    # zoom < 1 keeps the 3-D axis labels inside the figure (constrained layout ignores them).
    view.set_box_aspect(None, zoom=0.9)
    view.tick_params(axis="both", pad=-3, labelsize=6)
    view.tick_params(axis="z", pad=-2, labelsize=6)
    view.view_init(elev=22, azim=-60)
    for axis in (view.xaxis, view.yaxis, view.zaxis):
        axis.set_major_locator(MaxNLocator(5, integer=True))
    return top, view


def _segments(x: np.ndarray, y: np.ndarray, stroke: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Line segments between consecutive samples of the same stroke, and their indices."""
    same = (stroke[1:] == stroke[:-1]) & (stroke[1:] >= 0)
    index = np.flatnonzero(same)
    pts = np.column_stack([x, y])
    return np.stack([pts[index], pts[index + 1]], axis=1), index


def demonstration_figure(trajectory: pd.DataFrame, title: str | None = None) -> Figure:
    """Fig. 3: one human trajectory, force as colour (blue low, red high) with a colour bar.

    Pen-down segments are coloured by the mean force of their two samples; pen lifts (the
    rule of :mod:`hlstudy.kinematics.strokes`) are drawn as thin grey dotted lines.

    >>> import hlstudy as hl
    >>> demo = hl.load_demonstrations(characters=["B_Uppercase"])
    >>> fig = hl.demonstration_figure(demo.query("participant == 2 and repetition == 2"), "B")
    >>> fig.axes[0].get_title(), fig.axes[-1].get_ylabel()
    ('B', 'Force (N)')
    """
    x, y, f = (trajectory[c].to_numpy(float) for c in ("x_mm", "y_mm", "force_n"))
    t = continuous_time(trajectory).to_numpy(float) if "participant" in trajectory else trajectory["t_s"].to_numpy()
    stroke = human_stroke_index(x, y, f)
    norm = Normalize(vmin=float(f.min()), vmax=float(f.max()))
    with paper_style():
        fig = PaperFigure(figsize=(SINGLE_COLUMN_IN, 5.4), layout="constrained")
        top, view = _trajectory_axes(fig)
        segments, index = _segments(x, y, stroke)
        colours = (f[index] + f[index + 1]) / 2
        lines = LineCollection(segments, cmap=FORCE_CMAP, norm=norm, linewidths=1.6, capstyle="round",
                               gid="force-line")
        lines.set_array(colours)
        top.add_collection(lines)
        points = top.scatter(x, y, c=f, cmap=FORCE_CMAP, norm=norm, s=5, linewidths=0, zorder=3,
                             gid="samples")
        for i in np.flatnonzero(np.diff(stroke) > 0):
            top.plot(x[i:i + 2], y[i:i + 2], color=GREY, linestyle=":", linewidth=0.7, gid="pen-lift")
        top.autoscale_view()
        view.scatter(x, y, t, c=f, cmap=FORCE_CMAP, norm=norm, s=3, linewidths=0, depthshade=False)
        for s in np.unique(stroke):
            keep = stroke == s
            view.plot(x[keep], y[keep], t[keep], color="0.4", linewidth=0.4)
        bar = fig.colorbar(points, ax=top, location="right", shrink=0.8, pad=0.03, aspect=25)
        bar.set_label(FORCE_LABEL)
        if title:
            top.set_title(title)
    return fig


def generated_figure(generated: pd.DataFrame, training: pd.DataFrame, title: str | None = None, *,
                     reference: pd.DataFrame | None = None) -> Figure:
    """Fig. 4: a generated trajectory (black) over the demonstrations it was trained on (grey).

    ``training`` holds the demonstrations (one or more trajectories; ``participant`` and
    ``repetition`` tell them apart, time from each one's own start).  An optional ``x_sd_mm``
    / ``y_sd_mm`` pair of columns in ``generated`` (the learner's GMR standard deviations)
    is drawn as a shaded +-2 SD tube in the top view; an optional ``reference`` trajectory
    (e.g. the published one) as a thin dashed line.

    >>> import hlstudy as hl
    >>> learned = hl.learn_character(hl.load_demonstrations(characters=["L_Uppercase"]))
    >>> fig = hl.generated_figure(learned.tidy_trajectory(), learned.training_frame(), "L",
    ...                           reference=hl.load_generated(characters=["L_Uppercase"]))
    >>> fig.axes[0].get_title()
    'L'
    """
    gen = add_stroke_column(generated, ["char_id"]) if "stroke" not in generated else generated
    with paper_style():
        fig = PaperFigure(figsize=(SINGLE_COLUMN_IN, 5.0), layout="constrained")
        top, view = _trajectory_axes(fig)
        keys = [k for k in TRAJECTORY_KEYS if k in training.columns]
        for _, demo in training.groupby(keys, observed=True, sort=True):
            t = demo["t_s"].to_numpy(float)
            top.scatter(demo["x_mm"], demo["y_mm"], s=1.2, color=GREY, alpha=0.5, linewidths=0,
                        gid="training", rasterized=True)
            view.scatter(demo["x_mm"], demo["y_mm"], t - t[0], s=0.8, color=GREY, alpha=0.35,
                         linewidths=0, depthshade=False, rasterized=True)
        for s, part in gen[gen["stroke"] >= 0].groupby("stroke"):
            if {"x_sd_mm", "y_sd_mm"} <= set(part.columns):
                _tube(top, part)
            top.plot(part["x_mm"], part["y_mm"], color=GENERATED_COLOUR, linewidth=1.2, gid=f"stroke:{s}")
            view.plot(part["x_mm"], part["y_mm"], part["t_s"], color=GENERATED_COLOUR, linewidth=1.0)
        handles = []
        if reference is not None:
            ref = add_stroke_column(reference, ["char_id"])
            for s, part in ref[ref["stroke"] >= 0].groupby("stroke"):
                top.plot(part["x_mm"], part["y_mm"], color=REFERENCE_COLOUR, linewidth=0.7, linestyle="--",
                         gid=f"reference:{s}")
            handles.append(Line2D([], [], color=REFERENCE_COLOUR, linestyle="--", linewidth=0.7, label="published"))
        up = (gen["stroke"] < 0).to_numpy()
        runs = np.cumsum(np.concatenate([[True], up[1:] != up[:-1]]))
        for run in np.unique(runs[up]):
            lifted = gen[runs == run]
            top.plot(lifted["x_mm"], lifted["y_mm"], color=GENERATED_COLOUR, linestyle=":", linewidth=0.7,
                     gid="pen-up")
        handles = [Line2D([], [], color=GENERATED_COLOUR, label="generated"), *handles,
                   Line2D([], [], color=GREY, marker="o", linestyle="", markersize=2,
                          label=f"training ({training.groupby(keys, observed=True).ngroups} demos)")]
        if {"x_sd_mm", "y_sd_mm"} <= set(gen.columns):
            handles.append(Patch(color=TUBE_COLOUR, alpha=0.3, label="GMR ±2 SD"))
        fig.legend(handles=handles, loc="outside lower center", ncols=2, frameon=False, fontsize=7)
        if title:
            top.set_title(title)
    return fig


def _tube(ax, part: pd.DataFrame) -> None:
    """Shade +-2 SD around a stroke: one axis-aligned ellipse (2 SD in x and y) per sample."""
    from matplotlib.collections import EllipseCollection

    widths = 4 * part["x_sd_mm"].to_numpy(float)
    heights = 4 * part["y_sd_mm"].to_numpy(float)
    ax.add_collection(EllipseCollection(widths, heights, np.zeros(len(part)), units="xy",
                                        offsets=part[["x_mm", "y_mm"]].to_numpy(float),
                                        offset_transform=ax.transData, facecolors=TUBE_COLOUR,
                                        alpha=0.08, linewidths=0, gid="gmr-tube"))


def output_figure(generated: pd.DataFrame, title: str | None = None) -> Figure:
    """Fig. 5: every 100 Hz output sample; pen-down coloured by force, pen-up samples grey.

    >>> import hlstudy as hl
    >>> fig = hl.output_figure(hl.load_generated(characters=["E_Uppercase"]))
    >>> [a.get_gid() for a in fig.axes[0].collections]
    ['pen-down', 'pen-up']
    """
    contact = generated["contact"].to_numpy(bool)
    x, y, f, t = (generated[c].to_numpy(float) for c in ("x_mm", "y_mm", "force_n", "t_s"))
    down_force = f[contact]
    norm = Normalize(vmin=float(down_force.min()) if contact.any() else 0.0,
                     vmax=float(down_force.max()) if contact.any() else 1.0)
    with paper_style():
        fig = PaperFigure(figsize=(SINGLE_COLUMN_IN, 5.4), layout="constrained")
        top, view = _trajectory_axes(fig)
        points = top.scatter(x[contact], y[contact], c=down_force, cmap=FORCE_CMAP, norm=norm, s=3,
                             linewidths=0, gid="pen-down")
        top.scatter(x[~contact], y[~contact], color=GREY, s=3, linewidths=0, gid="pen-up")
        view.scatter(x[contact], y[contact], t[contact], c=down_force, cmap=FORCE_CMAP, norm=norm, s=2,
                     linewidths=0, depthshade=False)
        view.scatter(x[~contact], y[~contact], t[~contact], color=GREY, s=2, linewidths=0, depthshade=False)
        bar = fig.colorbar(points, ax=top, location="right", shrink=0.8, pad=0.03, aspect=25)
        bar.set_label(FORCE_LABEL)
        if title:
            top.set_title(title)
    return fig


def character_title(char_id: str, extra: str = "") -> str:
    """``"B (uppercase), participant 2, repetition 2"``-style title for a figure.

    >>> character_title("B_Uppercase", "participant 2")
    'B (uppercase), participant 2'
    """
    c = get_character(char_id)
    return f"{c.glyph} ({c.case.lower()})" + (f", {extra}" if extra else "")
