"""Rating-study stimuli: one animation per character of a robot drawing its trajectory, as
the paper's raters saw it (a simulated marker whose trace follows the applied force).

- Time: the pen moves at the file's own clock (the published trajectories are 100 Hz);
  frame k shows every sample up to t = k / fps, so an animation lasts its trajectory's
  duration, and its last frame is the whole character (a still).
- Pen lifts: a segment is drawn only where both of its samples touch the surface
  (``contact``); a pen-up move is not drawn (the pen's position is shown as a grey dot).
- Force: each segment's width and opacity grow linearly with its mean force over one range
  shared by all characters (:data:`FORCE_WIDTH_PX`, :data:`FORCE_ALPHA`), so that a firmer
  stroke looks darker and wider on every stimulus; ``legend`` draws the mapping.
- One canvas and one scale (mm per pixel) for all characters, so their sizes compare.

GIF frames are rendered by matplotlib and written by Pillow (no other program needed), with
no loop count, so that a browser plays each stimulus once and keeps its last frame; MP4 and
WebM go through matplotlib's ffmpeg writer (``ffmpeg`` on the PATH, else the binary of the
``imageio-ffmpeg`` wheel).  The same input gives the same GIF bytes and the same decoded
video frames.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CHAR_IDS
from hlstudy.errors import HlstudyError
from hlstudy.outputs import OutputFolder

#: Segment width (pixels at the default size) at the lowest and highest force of the set.
FORCE_WIDTH_PX = (1.0, 7.0)
#: Segment opacity at the lowest and highest force of the set.
FORCE_ALPHA = (0.35, 1.0)
DEFAULT_FPS = 25
DEFAULT_SIZE_PX = 480
FORMATS = ("gif", "mp4", "webm")
MARGIN_MM = 3.0
#: Frame rates a GIF shows in real time: its frame delays are whole hundredths of a second,
#: and browsers slow delays under 20 ms to 100 ms.
GIF_FPS = (1, 2, 4, 5, 10, 20, 25, 50)


class StimulusError(HlstudyError):
    """Stimuli that cannot be written as asked (format, size, frame rate, no ffmpeg)."""


def check_settings(fmt: str, size_px: int, fps: int) -> None:
    """Refuse settings whose stimuli would not show the robot's real timing or not encode.

    >>> check_settings("gif", 480, 30)
    Traceback (most recent call last):
    ...
    hlstudy.stimuli.StimulusError: a GIF at 30 fps would not play in real time (its frame delays are whole ...
    """
    if fmt not in FORMATS:
        raise StimulusError(f"unknown stimulus format {fmt!r}: choose one of {', '.join(FORMATS)}")
    if fmt == "gif" and fps not in GIF_FPS:
        raise StimulusError(f"a GIF at {fps} fps would not play in real time (its frame delays are whole "
                            f"hundredths of a second, and browsers slow those under 20 ms): choose --fps from "
                            f"{', '.join(map(str, GIF_FPS))}, or --format mp4 / webm")
    if fmt != "gif" and size_px % 2:
        raise StimulusError(f"{fmt.upper()} needs an even size (its colour planes are half the size): --size "
                            f"{size_px + 1}")
    if fmt != "gif" and ffmpeg_executable() is None:
        raise StimulusError(f"{fmt.upper()} stimuli need ffmpeg: on the PATH (Debian: apt-get install ffmpeg) or "
                            "from the imageio-ffmpeg wheel (pip install 'hlstudy[video]'); GIF needs nothing more: "
                            "--format gif")


@dataclass(frozen=True)
class Canvas:
    """The shared drawing area (mm) and force range (N) of a set of trajectories."""

    xlim: tuple[float, float]
    ylim: tuple[float, float]
    force: tuple[float, float]

    @classmethod
    def of(cls, trajectories: pd.DataFrame) -> Canvas:
        """A square canvas holding every trajectory, and the force range of pen-down samples.

        >>> frame = pd.DataFrame({"x_mm": [0.0, 10.0], "y_mm": [0.0, 4.0], "force_n": [0.5, 1.5],
        ...                       "contact": [True, True]})
        >>> Canvas.of(frame)
        Canvas(xlim=(-3.0, 13.0), ylim=(-6.0, 10.0), force=(0.5, 1.5))
        """
        x, y = trajectories["x_mm"].to_numpy(float), trajectories["y_mm"].to_numpy(float)
        half = float(max(np.ptp(x), np.ptp(y))) / 2 + MARGIN_MM
        cx, cy = float(x.max() + x.min()) / 2, float(y.max() + y.min()) / 2
        down = trajectories["force_n"].to_numpy(float)[trajectories["contact"].to_numpy(bool)]
        force = (float(down.min()), float(down.max())) if len(down) else (0.0, 1.0)
        return cls((cx - half, cx + half), (cy - half, cy + half), force)

    def style(self, force_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(width in px at the default size, opacity) of segments with these mean forces.

        >>> Canvas((0, 1), (0, 1), (1.0, 2.0)).style(np.array([1.0, 1.5, 2.0]))[0].tolist()
        [1.0, 4.0, 7.0]
        """
        lo, hi = self.force
        share = np.clip((np.asarray(force_n, dtype=float) - lo) / ((hi - lo) or 1.0), 0.0, 1.0)
        width = FORCE_WIDTH_PX[0] + share * (FORCE_WIDTH_PX[1] - FORCE_WIDTH_PX[0])
        alpha = FORCE_ALPHA[0] + share * (FORCE_ALPHA[1] - FORCE_ALPHA[0])
        return width, alpha


def frame_count(duration_s: float, fps: int) -> int:
    """Frames of an animation of this duration: frame k at t = k / fps from t = 0 until the
    first frame at or after the end, ceil(duration x fps) + 1.

    >>> frame_count(2.76, 25), frame_count(2.0, 25)
    (70, 51)
    """
    return int(np.ceil(duration_s * fps - 1e-9)) + 1


def _segments(trajectory: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pen-down segments (n, 2, 2) in mm, their end times (s), mean forces (N), and all points."""
    t = trajectory["t_s"].to_numpy(float)
    t = t - t[0]
    xy = trajectory[["x_mm", "y_mm"]].to_numpy(float)
    force = trajectory["force_n"].to_numpy(float)
    contact = trajectory["contact"].to_numpy(bool)
    down = contact[:-1] & contact[1:]
    segments = np.stack([xy[:-1], xy[1:]], axis=1)[down]
    return segments, t[1:][down], ((force[:-1] + force[1:]) / 2)[down], np.column_stack([t, xy])


def _figure(size_px: int, canvas: Canvas):
    from matplotlib.figure import Figure

    dpi = 100
    fig = Figure(figsize=(size_px / dpi, size_px / dpi), dpi=dpi, facecolor="white")
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(*canvas.xlim)
    ax.set_ylim(*canvas.ylim)
    ax.set_aspect("equal")
    ax.axis("off")
    return fig, ax


def _paint(forces: np.ndarray, canvas: Canvas, size_px: int) -> tuple[np.ndarray, np.ndarray]:
    """(RGBA colours, line widths in points) of segments with these mean forces."""
    width, alpha = canvas.style(forces)
    colours = np.zeros((len(width), 4))
    colours[:, 3] = alpha
    # widths scale with the image so that a stimulus looks the same at any size
    return colours, width * size_px / DEFAULT_SIZE_PX * 0.72


def _collection(segments: np.ndarray, forces: np.ndarray, canvas: Canvas, size_px: int):
    from matplotlib.collections import LineCollection

    colours, widths = _paint(forces, canvas, size_px)
    return LineCollection(list(segments), colors=colours, linewidths=widths, capstyle="round", joinstyle="round")


def still(trajectory: pd.DataFrame, canvas: Canvas, size_px: int = DEFAULT_SIZE_PX) -> np.ndarray:
    """The whole character as one RGB image (what the animation's last frame shows).

    >>> import hlstudy as hl
    >>> g = hl.load_generated(characters=["L_Uppercase"])
    >>> still(g, Canvas.of(g), 120).shape
    (120, 120, 3)
    """
    drawing = _Drawing(trajectory, canvas, size_px)
    drawing.at(drawing.duration)
    return _rgb(drawing.fig)


def _rgb(fig) -> np.ndarray:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    agg = FigureCanvasAgg(fig)
    agg.draw()
    return np.asarray(agg.buffer_rgba())[:, :, :3].copy()


def ffmpeg_executable() -> str | None:
    """The ffmpeg program the video writers use: ``ffmpeg`` on the PATH, else the binary of
    the ``imageio-ffmpeg`` wheel (``pip install hlstudy[video]``), else None.

    >>> found = ffmpeg_executable()
    >>> found is None or "ffmpeg" in Path(found).name
    True
    """
    import shutil

    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return None


class _Drawing:
    """One character's figure, redrawn at time t: the segments ended by t and the pen."""

    def __init__(self, trajectory: pd.DataFrame, canvas: Canvas, size_px: int) -> None:
        self.segments, self.ends, self.forces, self.points = _segments(trajectory)
        self.duration = float(self.points[-1, 0])
        self.canvas, self.size_px = canvas, size_px
        self.fig, ax = _figure(size_px, canvas)
        self.lines = _collection(self.segments[:0], self.forces[:0], canvas, size_px)
        ax.add_collection(self.lines)
        (self.pen,) = ax.plot([], [], "o", color="0.55", markersize=3 * size_px / DEFAULT_SIZE_PX)

    def at(self, t_s: float) -> None:
        now = min(t_s, self.duration)
        shown = self.ends <= now + 1e-9
        colours, widths = _paint(self.forces[shown], self.canvas, self.size_px)
        self.lines.set_segments(list(self.segments[shown]))
        self.lines.set_color(colours)
        self.lines.set_linewidth(widths)
        i = int(np.searchsorted(self.points[:, 0], now + 1e-9, side="right")) - 1
        self.pen.set_data([self.points[i, 1]], [self.points[i, 2]])


def _write_gif(drawing: _Drawing, path: Path, n_frames: int, fps: int) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    agg = FigureCanvasAgg(drawing.fig)
    frames = []
    for k in range(n_frames):
        drawing.at(k / fps)
        agg.draw()
        # black ink over white and a grey pen: every pixel is grey, so 8-bit grey is exact
        frames.append(Image.fromarray(np.asarray(agg.buffer_rgba())[:, :, 0].copy(), mode="L"))
    # no loop count is written, so a browser plays the stimulus once and keeps its last frame
    frames[0].save(path, format="GIF", save_all=True, append_images=frames[1:], duration=round(1000 / fps))


def _write_video(drawing: _Drawing, path: Path, n_frames: int, fps: int, fmt: str) -> None:
    import matplotlib
    from matplotlib import animation

    executable = ffmpeg_executable()
    codec = ["-c:v", "libx264", "-crf", "18", "-preset", "medium"] if fmt == "mp4" else \
        ["-c:v", "libvpx-vp9", "-crf", "24", "-b:v", "0", "-row-mt", "0"]
    # one thread and bit-exact muxing: the same input gives the same decoded frames (and bytes)
    extra = [*codec, "-pix_fmt", "yuv420p", "-threads", "1", "-map_metadata", "-1", "-fflags", "+bitexact",
             "-flags:v", "+bitexact"]
    with matplotlib.rc_context({"animation.ffmpeg_path": executable}):
        writer = animation.FFMpegWriter(fps=fps, extra_args=extra)
        with writer.saving(drawing.fig, str(path), dpi=100):
            for k in range(n_frames):
                drawing.at(k / fps)
                writer.grab_frame()


def animate(trajectory: pd.DataFrame, path: str | Path, canvas: Canvas, *, fmt: str = "gif",
            size_px: int = DEFAULT_SIZE_PX, fps: int = DEFAULT_FPS) -> Path:
    """Write one stimulus (``fmt``: gif, mp4, webm) of ``trajectory`` (one character, the
    published CSV's columns) and return its path.  A GIF plays once (no loop count).

    >>> import tempfile, hlstudy as hl
    >>> g = hl.load_generated(characters=["L_Uppercase"])
    >>> out = animate(g, Path(tempfile.mkdtemp()) / "L.gif", Canvas.of(g), size_px=80, fps=10)
    >>> from PIL import Image
    >>> Image.open(out).n_frames == frame_count(float(g["t_s"].max() - g["t_s"].min()), 10)
    True
    """
    check_settings(fmt, size_px, fps)
    path = Path(path)
    drawing = _Drawing(trajectory, canvas, size_px)
    n_frames = frame_count(drawing.duration, fps)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "gif":
        _write_gif(drawing, path, n_frames, fps)
    else:
        _write_video(drawing, path, n_frames, fps, fmt)
    return path


def legend(canvas: Canvas, size_px: int = DEFAULT_SIZE_PX):
    """A figure of the force mapping: segments at five forces across the set's range."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size_px / 100, size_px / 200), dpi=100, facecolor="white")
    ax = fig.add_axes((0.08, 0.3, 0.84, 0.55))
    forces = np.linspace(*canvas.force, 5)
    width, alpha = canvas.style(forces)
    for i, (f, w, a) in enumerate(zip(forces, width, alpha, strict=True)):
        ax.plot([i - 0.35, i + 0.35], [0, 0], color=(0, 0, 0, a), linewidth=w * 0.72, solid_capstyle="round")
        ax.text(i, -0.6, f"{f:.2f} N", ha="center", va="top", fontsize=8)
    ax.set_xlim(-0.6, 4.6)
    ax.set_ylim(-1.2, 0.6)
    ax.axis("off")
    fig.suptitle("Trace width and opacity follow the applied force", fontsize=9)
    return fig


def stimulus_bytes(job: tuple[pd.DataFrame, Canvas, str, int, int]) -> bytes:
    """The file of one stimulus as bytes (a job of :func:`hlstudy.parallel.map_in_order`:
    (trajectory, canvas, format, size in px, fps))."""
    import tempfile

    trajectory, canvas, fmt, size_px, fps = job
    with tempfile.TemporaryDirectory() as tmp:
        return animate(trajectory, Path(tmp) / f"stimulus.{fmt}", canvas, fmt=fmt, size_px=size_px,
                       fps=fps).read_bytes()


#: Familiarisation stimuli per set by default: human demonstrations the robot draws, never rated.
DEFAULT_PRACTICE = 2


def practice_trajectories(demonstrations: pd.DataFrame, count: int = DEFAULT_PRACTICE) -> pd.DataFrame:
    """``count`` human demonstrations to practise on, as trajectories the robot draws: distinct
    characters in a seeded order (the experiment's practice seed), of each the first
    participant's first repetition, pen lifts found by the authors' rule (a stroke's first
    sample is pen-up, so no line joins two strokes).  Columns: ``practice_id``
    (``practice-1``, ...), ``char_id``, ``participant``, ``repetition``, ``t_s``, ``x_mm``,
    ``y_mm``, ``force_n``, ``contact``.

    >>> import hlstudy as hl
    >>> p = practice_trajectories(hl.load_demonstrations(characters=["B_Uppercase", "I_Lowercase"]), 2)
    >>> sorted(p["practice_id"].unique()), p["contact"].dtype.name
    (['practice-1', 'practice-2'], 'bool')
    """
    from hlstudy.experiment.order import PRACTICE_SEED, trial_order

    characters = list(pd.unique(demonstrations["char_id"].astype(str)))
    if count > len(characters):
        raise StimulusError(f"{count} practice stimuli need as many characters; the demonstrations have "
                            f"{len(characters)}")
    parts = []
    for k, char in enumerate(trial_order(PRACTICE_SEED, characters)[:count], start=1):
        rows = demonstrations[demonstrations["char_id"].astype(str) == char]
        first = rows.sort_values(["participant", "repetition", "sample"]).iloc[0]
        one = rows[(rows["participant"] == first["participant"]) & (rows["repetition"] == first["repetition"])]
        parts.append(_as_drawn(one, "practice_id", f"practice-{k}"))
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(
        columns=["practice_id", "char_id", "participant", "repetition", "t_s", "x_mm", "y_mm", "force_n", "contact"])


def _as_drawn(one: pd.DataFrame, id_column: str, id_value: str) -> pd.DataFrame:
    """One demonstration as a trajectory the robot draws: pen lifts by the authors' rule (a
    stroke's first sample is pen-up, so no line joins two strokes)."""
    from hlstudy.kinematics.strokes import human_stroke_index

    one = one.sort_values("sample")
    stroke = human_stroke_index(one["x_mm"].to_numpy(), one["y_mm"].to_numpy(), one["force_n"].to_numpy())
    starts = np.concatenate([[False], np.diff(stroke) > 0])
    return pd.DataFrame({
        id_column: id_value, "char_id": str(one["char_id"].iloc[0]), "participant": one["participant"].to_numpy(),
        "repetition": one["repetition"].to_numpy(), "t_s": one["t_s"].to_numpy(float),
        "x_mm": one["x_mm"].to_numpy(float), "y_mm": one["y_mm"].to_numpy(float),
        "force_n": one["force_n"].to_numpy(float), "contact": ~starts})


#: The seed of the forced-choice experiment's draw of human demonstrations (the same for every build).
HUMAN_SEED = "human-stimuli"


def human_trajectories(demonstrations: pd.DataFrame, characters: list[str] | None = None, *,
                       practice: pd.DataFrame | None = None, seed: str = HUMAN_SEED) -> pd.DataFrame:
    """One human demonstration per character for the forced-choice experiment, as trajectories
    the robot draws: a seeded draw balanced over the demonstrators (the participants in a
    seeded order, dealt to the characters in turn, so each demonstrator gives 2 or 3 of the 52;
    a demonstrator without that character passes it to the next), of that participant's
    repetitions one in a seeded order, never a practice stimulus's.  Columns: ``stimulus_id``
    (``human-<char_id>``), ``char_id``, ``participant``, ``repetition``, ``t_s``, ``x_mm``,
    ``y_mm``, ``force_n``, ``contact``.

    >>> import hlstudy as hl
    >>> h = human_trajectories(hl.load_demonstrations(characters=["B_Uppercase", "I_Lowercase"]))
    >>> sorted(h["stimulus_id"].unique()), h.groupby("stimulus_id")["participant"].nunique().tolist()
    (['human-B_Uppercase', 'human-I_Lowercase'], [1, 1])
    """
    from hlstudy.cohorts.simulate_forced_choice import stimulus_id
    from hlstudy.experiment.order import trial_order

    ids = demonstrations["char_id"].astype(str)
    by_character = dict(list(demonstrations.groupby(ids, sort=False)))
    characters = list(characters or [c for c in CHAR_IDS if c in by_character])
    taken = set() if practice is None or practice.empty else set(
        practice[["char_id", "participant", "repetition"]].drop_duplicates().itertuples(index=False, name=None))
    people = trial_order(seed, sorted(demonstrations["participant"].astype(str).unique()))
    parts = []
    for k, char in enumerate(characters):
        rows = by_character.get(char)
        if rows is None:
            raise StimulusError(f"no human demonstration of {char}")
        for person in people[k % len(people):] + people[:k % len(people)]:
            mine = rows[rows["participant"].astype(str) == person]
            repetitions = [r for r in sorted(mine["repetition"].unique()) if (char, mine["participant"].iloc[0], r)
                           not in taken] if len(mine) else []
            if repetitions:
                chosen = trial_order(f"{seed}:{char}", [str(r) for r in repetitions])[0]
                one = mine[mine["repetition"].astype(str) == chosen]
                parts.append(_as_drawn(one, "stimulus_id", stimulus_id("human", char)))
                break
        else:
            raise StimulusError(f"every demonstration of {char} is a practice stimulus")
    return pd.concat(parts, ignore_index=True)


def _centred(trajectory: pd.DataFrame, canvas: Canvas, centre: tuple[float, float] | None = None) -> pd.DataFrame:
    """A human trajectory moved (and shrunk if it must be) into the rated set's canvas, so that
    it is drawn at the same scale and with the same force mapping as the stimuli rated; its
    centre at ``centre`` (mm; default the canvas's)."""
    x, y = trajectory["x_mm"].to_numpy(float), trajectory["y_mm"].to_numpy(float)
    width = max(np.ptp(x), np.ptp(y), 1e-9)
    room = min(canvas.xlim[1] - canvas.xlim[0], canvas.ylim[1] - canvas.ylim[0]) * 0.9
    scale = min(1.0, room / width)
    tx, ty = centre or (sum(canvas.xlim) / 2, sum(canvas.ylim) / 2)
    half = width * scale / 2  # the whole drawing stays on the canvas
    tx = float(np.clip(tx, canvas.xlim[0] + half, canvas.xlim[1] - half))
    ty = float(np.clip(ty, canvas.ylim[0] + half, canvas.ylim[1] - half))
    cx, cy = (x.max() + x.min()) / 2, (y.max() + y.min()) / 2
    return trajectory.assign(x_mm=(x - cx) * scale + tx, y_mm=(y - cy) * scale + ty)


def _centre(trajectory: pd.DataFrame) -> tuple[float, float]:
    x, y = trajectory["x_mm"].to_numpy(float), trajectory["y_mm"].to_numpy(float)
    return float(x.max() + x.min()) / 2, float(y.max() + y.min()) / 2


def stimulus_set(generated: pd.DataFrame, *, fmt: str = "gif", size_px: int = DEFAULT_SIZE_PX,
                 fps: int = DEFAULT_FPS, jobs: int = 1, progress: bool = False,
                 practice: pd.DataFrame | None = None,
                 human: pd.DataFrame | None = None) -> tuple[dict[str, bytes], dict]:
    """Every character's stimulus, the practice stimuli (``practice``: from
    :func:`practice_trajectories`, drawn on the same canvas, never rated), the human stimuli of a
    forced-choice experiment (``human``: from :func:`human_trajectories`, each drawn on the same
    canvas with the same force mapping, centred where the robot drawing of its character is) and
    the legend, as file bytes by file name, and a description (canvas, force mapping, frames and
    duration per character, ``practice`` and ``human``: id, file, duration and source of each).

    >>> import hlstudy as hl
    >>> files, about = stimulus_set(hl.load_generated(characters=["L_Uppercase"]), size_px=60, fps=5)
    >>> sorted(files), about["characters"]["L_Uppercase"]["frames"], files["legend.png"][:4] == b"\\x89PNG"
    (['L_Uppercase.gif', 'legend.png'], 10, True)
    """
    import io

    from hlstudy.parallel import map_in_order

    check_settings(fmt, size_px, fps)
    canvas = Canvas.of(generated)
    parts = [(str(c), part) for c, part in generated.groupby(generated["char_id"].astype(str), sort=False)]
    extra = [] if practice is None or practice.empty else [
        (str(k), _centred(part, canvas)) for k, part in practice.groupby("practice_id", sort=False)]
    centres = {c: _centre(part) for c, part in parts}
    people = [] if human is None or human.empty else [
        (str(k), _centred(part, canvas, centres.get(str(part["char_id"].iloc[0]))))
        for k, part in human.groupby("stimulus_id", sort=False)]
    durations = {c: float(part["t_s"].max() - part["t_s"].min()) for c, part in parts + extra + people}
    blobs = map_in_order(stimulus_bytes, [(part, canvas, fmt, size_px, fps) for _, part in parts + extra + people],
                         jobs, "stimuli" if progress else None)
    buffer = io.BytesIO()
    legend(canvas, size_px).savefig(buffer, format="png", metadata={"Software": None})
    about = {"format": fmt, "fps": fps, "size_px": size_px,
             "canvas_mm": {"x": list(canvas.xlim), "y": list(canvas.ylim)},
             "force_range_n": list(canvas.force), "width_px": list(FORCE_WIDTH_PX), "opacity": list(FORCE_ALPHA),
             "mapping": "width and opacity linear in the segment's mean force over force_range_n",
             "characters": {c: {"file": f"{c}.{fmt}", "duration_s": durations[c],
                                "frames": frame_count(durations[c], fps)} for c, _ in parts}}
    if extra:
        about["practice"] = [
            {"id": k, "file": f"{k}.{fmt}", "duration_s": durations[k], "frames": frame_count(durations[k], fps),
             "from": f"human demonstration of {part['char_id'].iloc[0]} (participant {part['participant'].iloc[0]}, "
                     f"repetition {part['repetition'].iloc[0]}), centred on the canvas; for familiarisation only"}
            for k, part in extra]
    if people:
        about["human"] = [
            {"id": k, "character": str(part["char_id"].iloc[0]), "file": f"{k}.{fmt}", "duration_s": durations[k],
             "frames": frame_count(durations[k], fps),
             "from": f"human demonstration (participant {part['participant'].iloc[0]}, repetition "
                     f"{part['repetition'].iloc[0]}), drawn as the robot drawings are"}
            for k, part in people]
    files = {f"{name}.{fmt}": blob for (name, _), blob in zip(parts + extra + people, blobs, strict=True)}
    files["legend.png"] = buffer.getvalue()
    about["files"] = sorted([*files, "stimuli.json"])
    return files, about


def write_stimuli(generated: pd.DataFrame, folder: OutputFolder, *, fmt: str = "gif", size_px: int = DEFAULT_SIZE_PX,
                  fps: int = DEFAULT_FPS, jobs: int = 1, progress: bool = False,
                  practice: pd.DataFrame | None = None, human: pd.DataFrame | None = None) -> tuple[int, list[str]]:
    """Write the :func:`stimulus_set` of ``generated`` into ``folder`` (the stimuli, ``legend.png``
    and ``stimuli.json``), removing what an earlier set there had and this one does not;
    returns the number of stimuli and the names removed."""
    files, about = stimulus_set(generated, fmt=fmt, size_px=size_px, fps=fps, jobs=jobs, progress=progress,
                                practice=practice, human=human)
    files["stimuli.json"] = (json.dumps(folder.mark_json(about), indent=2) + "\n").encode("utf-8")
    return len(about["characters"]), folder.replace_set(files, "stimuli.json")
