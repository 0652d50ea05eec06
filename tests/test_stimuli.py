"""`hlstudy stimuli`: one animation per character, real-time clock, force-styled trace,
pen-up moves not drawn, a shared canvas, byte-identical GIFs (issue 17, first part)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import hlstudy as hl
from conftest import shipped_root
from hlstudy.stimuli import Canvas, animate, frame_count, still

SHIPPED = shipped_root()  # the session's scratch project: only what the repository ships

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def generated():
    return hl.load_generated(characters=["i_lower", "B_Uppercase"])


def test_frames_follow_the_clock_and_the_last_is_the_still(generated, tmp_path):
    canvas = Canvas.of(hl.load_generated())
    b = generated[generated["char_id"] == "B_Uppercase"]
    path = animate(b, tmp_path / "B.gif", canvas, size_px=160, fps=20)
    image = Image.open(path)
    duration = float(b["t_s"].max() - b["t_s"].min())
    assert image.n_frames == frame_count(duration, 20) == int(np.ceil(duration * 20)) + 1
    image.seek(image.n_frames - 1)
    last = np.asarray(image.convert("RGB"))
    assert np.array_equal(last, still(b, canvas, 160))
    image.seek(image.n_frames // 2)
    middle = np.asarray(image.convert("RGB"))
    image.seek(0)
    first = np.asarray(image.convert("RGB"))
    dark = [int((frame.min(axis=2) < 128).sum()) for frame in (first, middle, last)]
    assert dark[0] < 30 < dark[1] < dark[2]  # the trace grows from the pen's dot to the whole character
    assert animate(b, tmp_path / "again.gif", canvas, size_px=160, fps=20).read_bytes() == path.read_bytes()


def test_pen_up_moves_are_not_drawn(generated):
    i = generated[generated["char_id"] == "I_Lowercase"].copy()
    canvas = Canvas.of(i)
    drawn = still(i, canvas, 200)
    lifted = still(i.assign(contact=False), canvas, 200)
    assert (drawn.min(axis=2) < 100).sum() > 50            # the strokes are drawn
    assert (lifted.min(axis=2) < 100).sum() < 10           # with every sample up, only the pen's dot


def test_force_sets_width_and_opacity_on_one_scale():
    canvas = Canvas((0, 1), (0, 1), (0.5, 1.5))
    width, alpha = canvas.style(np.array([0.5, 1.0, 1.5, 3.0]))
    assert width.tolist() == [1.0, 4.0, 7.0, 7.0] and alpha[0] == pytest.approx(0.35) and alpha[-1] == 1.0


def test_a_gif_plays_once(generated, tmp_path):
    path = animate(generated[generated["char_id"] == "I_Lowercase"], tmp_path / "i.gif", Canvas.of(generated),
                   size_px=64, fps=10)
    image = Image.open(path)
    assert "loop" not in image.info and b"NETSCAPE2.0" not in path.read_bytes()  # no loop extension
    assert image.info["duration"] == 100


def test_video_formats_need_ffmpeg_and_say_so(generated, tmp_path, monkeypatch):
    import hlstudy.stimuli as stimuli

    b = generated[generated["char_id"] == "B_Uppercase"]
    with pytest.raises(stimuli.StimulusError, match="even size"):
        animate(b, tmp_path / "B.mp4", Canvas.of(generated), fmt="mp4", size_px=161)
    monkeypatch.setattr(stimuli, "ffmpeg_executable", lambda: None)
    with pytest.raises(stimuli.StimulusError, match="need ffmpeg: on the PATH .* imageio-ffmpeg"):
        animate(b, tmp_path / "B.mp4", Canvas.of(generated), fmt="mp4")
    from hlstudy.cli import main

    assert main(["--root", str(SHIPPED), "stimuli", "--format", "webm", "--out", str(tmp_path / "v")]) == 2
    assert not (tmp_path / "v").exists()


@pytest.mark.parametrize("fps", [3, 30, 60, 100])
def test_a_gif_is_only_written_at_a_frame_rate_it_plays_in_real_time(generated, tmp_path, fps, capsys):
    from hlstudy.cli import main
    from hlstudy.stimuli import GIF_FPS, StimulusError

    assert all(100 % f == 0 and 100 // f >= 2 for f in GIF_FPS)  # whole hundredths, no delay under 20 ms
    with pytest.raises(StimulusError, match=f"a GIF at {fps} fps would not play in real time"):
        animate(generated[generated["char_id"] == "B_Uppercase"], tmp_path / "B.gif", Canvas.of(generated), fps=fps)
    assert main(["--root", str(SHIPPED), "stimuli", "--fps", str(fps), "--out", str(tmp_path / "s")]) == 2
    assert "choose --fps from 1, 2, 4, 5, 10, 20, 25, 50" in capsys.readouterr().err


def test_gif_frame_delays_add_up_to_the_trajectory_s_duration(generated, tmp_path):
    b = generated[generated["char_id"] == "B_Uppercase"]
    image = Image.open(animate(b, tmp_path / "B.gif", Canvas.of(generated), size_px=64, fps=20))
    delays = []
    for k in range(image.n_frames):
        image.seek(k)
        delays.append(image.info["duration"])
    duration = float(b["t_s"].max() - b["t_s"].min())
    assert set(delays) == {50} and (len(delays) - 1) * 0.05 == pytest.approx(np.ceil(duration * 20) / 20)


def _decoded(path: Path, size: int) -> np.ndarray:
    import subprocess

    from hlstudy.stimuli import ffmpeg_executable

    raw = subprocess.run([ffmpeg_executable(), "-v", "error", "-i", str(path), "-f", "rawvideo", "-pix_fmt", "gray",
                          "-"], capture_output=True, check=True).stdout
    return np.frombuffer(raw, np.uint8).reshape(-1, size, size)


@pytest.mark.parametrize("fmt", ["mp4", "webm"])
def test_a_decoded_video_has_the_clock_s_frames_and_ends_on_the_still(generated, tmp_path, fmt):
    from hlstudy.stimuli import ffmpeg_executable

    if ffmpeg_executable() is None:  # the test extra installs imageio-ffmpeg, so CI runs this
        pytest.skip("no ffmpeg and no imageio-ffmpeg")
    canvas = Canvas.of(hl.load_generated())
    b = generated[generated["char_id"] == "B_Uppercase"]
    frames = _decoded(animate(b, tmp_path / f"B.{fmt}", canvas, fmt=fmt, size_px=160, fps=20), 160)
    duration = float(b["t_s"].max() - b["t_s"].min())
    assert len(frames) == frame_count(duration, 20) == int(np.ceil(duration * 20)) + 1
    # lossy coding: the last frame is the still up to coding noise, and far from the frame before the end
    reference = still(b, canvas, 160)[:, :, 0].astype(int)
    error = np.abs(frames[-1].astype(int) - reference)
    assert error.mean() < 0.5 and np.percentile(error, 99) <= 6
    assert np.abs(frames[len(frames) // 2].astype(int) - reference).mean() > 5 * error.mean()
    again = _decoded(animate(b, tmp_path / f"again.{fmt}", canvas, fmt=fmt, size_px=160, fps=20), 160)
    assert np.array_equal(again, frames)


def test_stimuli_command_from_a_folder_of_trajectories(tmp_path, capsys, dataset_dir):
    from hlstudy.cli import main

    source = tmp_path / "trajectories"
    source.mkdir()
    for name in ("RL_I_Lowercase.csv", "RL_B_Uppercase.csv"):
        shutil.copy(dataset_dir / "generated" / name, source / name)
    out = tmp_path / "stimuli"
    assert main(["--root", str(SHIPPED), "stimuli", "--from", str(source), "--out", str(out), "--size", "96",
                 "--fps", "10"]) == 0
    assert "wrote 2 stimuli" in capsys.readouterr().out
    about = json.loads((out / "stimuli.json").read_text())
    assert sorted(about["characters"]) == ["B_Uppercase", "I_Lowercase"] and about["fps"] == 10
    for entry in about["characters"].values():
        assert Image.open(out / entry["file"]).n_frames == entry["frames"]
    assert Image.open(out / "legend.png").size[0] == 96
    manifest = json.loads((out / ".hlstudy-outputs.json").read_text())
    assert {"B_Uppercase.gif", "I_Lowercase.gif", "legend.png", "stimuli.json"} <= set(manifest["files"])
    # the practice stimuli: human demonstrations drawn on the same canvas, never among the rated
    assert [p["id"] for p in about["practice"]] == ["practice-1", "practice-2"]
    for entry in about["practice"]:
        gif = Image.open(out / entry["file"])
        played = 0
        for k in range(gif.n_frames):  # a pause with the pen lifted is one frame held longer
            gif.seek(k)
            played += gif.info["duration"]
        assert played == entry["frames"] * 100 and "human demonstration of" in entry["from"]
    assert main(["--root", str(SHIPPED), "stimuli", "--from", str(tmp_path / "nowhere"), "--out", str(out)]) == 2
    (source / "RL_B_Uppercase.csv").unlink()  # one character fewer: its old stimulus is removed
    assert main(["--root", str(SHIPPED), "stimuli", "--from", str(source), "--out", str(out), "--size", "96",
                 "--fps", "10"]) == 0
    assert "removed 1 file of the earlier stimulus set" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir() if p.name != ".hlstudy-outputs.json") == [
        "I_Lowercase.gif", "legend.png", "practice-1.gif", "practice-2.gif", "stimuli.json"]
