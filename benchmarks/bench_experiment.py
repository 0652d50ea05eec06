"""Experiment build benchmark (`make bench`): `hlstudy experiment build` with all 52
stimuli made from the published trajectories (GIF, 480 px, 25 fps) in the default worker
processes, jsPsych from the cache after a first fetch.  Goal: under 60 s on 2 cores."""

from pathlib import Path

from hlstudy.cli import main
from hlstudy.experiment.jspsych import jspsych_files

REPO = Path(__file__).resolve().parents[1]


def test_experiment_build_with_52_stimuli(benchmark, dataset_dir, tmp_path):
    jspsych_files()  # the first build of a machine also downloads ~0.8 MB from the npm registry

    def build(k=[0]):  # noqa: B006 - a fresh folder per round
        k[0] += 1
        return main(["--root", str(REPO), "--data-dir", str(dataset_dir), "experiment", "build", "--out",
                     str(tmp_path / f"experiment{k[0]}")])

    assert benchmark.pedantic(build, rounds=2, iterations=1) == 0
    assert len(list((tmp_path / "experiment1" / "stimuli").glob("*.gif"))) == 52
