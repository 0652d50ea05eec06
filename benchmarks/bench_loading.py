"""Loading benchmarks: `make bench` (pytest-benchmark). Goal: 52 human files in < 1 s."""

from hlstudy.data import load_demonstrations, load_generated


def test_load_all_human_files(benchmark, dataset_dir):
    frame = benchmark(load_demonstrations, dataset_dir / "human")
    assert len(frame) == 300_096


def test_load_all_generated_files(benchmark, dataset_dir):
    frame = benchmark(load_generated, dataset_dir / "generated")
    assert len(frame) == 14_091
