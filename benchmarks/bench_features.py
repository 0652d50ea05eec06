"""Feature benchmarks: `make bench`. Goal: all 3,142 human trajectories in < 3 s."""

import pytest

from hlstudy.kinematics.features import feature_tables


@pytest.fixture(scope="module")
def human(dataset_dir):
    from hlstudy.data import load_demonstrations

    return load_demonstrations(dataset_dir / "human")


def test_features_of_all_human_trajectories(benchmark, human):
    traj, _ = benchmark.pedantic(feature_tables, args=(human,), rounds=3, iterations=1)
    assert len(traj) == 3142


def test_features_of_the_generated_trajectories(benchmark, generated):
    traj, _ = benchmark(feature_tables, generated)
    assert len(traj) == 52
