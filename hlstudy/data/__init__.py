"""Dataset acquisition and loaders of the demonstration and generated trajectories."""

from hlstudy.data.demonstrations import (
    continuous_time,
    find_time_quirks,
    load_demonstrations,
    read_demonstration_file,
)
from hlstudy.data.fetch import fetch_dataset, verify_dataset
from hlstudy.data.generated import load_generated, read_generated_file

__all__ = [
    "continuous_time",
    "fetch_dataset",
    "find_time_quirks",
    "load_demonstrations",
    "load_generated",
    "read_demonstration_file",
    "read_generated_file",
    "verify_dataset",
]
