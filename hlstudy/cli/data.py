"""``hlstudy data fetch | verify | quirks`` and ``hlstudy tables``: the demonstration dataset
and the paper's Tables I and II."""

from __future__ import annotations

import argparse
from pathlib import Path

from hlstudy.cli.options import (
    add_dataset_option,
    add_output_options,
    dataset,
    input_path,
    print_json,
    print_tables,
    print_written,
    requested_folder,
)
from hlstudy.cli.registry import Commands
from hlstudy.paths import ProjectPaths

#: The commands of this module and their one-line help (read by :mod:`hlstudy.cli.registry`).
COMMANDS = {
    "data": "get and check the demonstration dataset",
    "tables": "Tables I and II (and paper-vs-files comparisons) from the raw files",
}


def add_data(c: Commands) -> None:
    data = c.group("data", "Get and check the public demonstration dataset.",
                   "hlstudy data fetch --from ../shared/data/demonstrations")
    p = c.add("fetch", fetch, "hlstudy data fetch --from ../shared/data/demonstrations",
              "download the pinned dataset (or copy it with --from) and verify every checksum", data)
    p.add_argument("--from", dest="source", metavar="DIR", type=input_path,
                   help="copy from a local folder with human/ and generated/ (default: $HLSTUDY_DATA_FROM, else "
                        "download)")
    p.add_argument("--force", action="store_true", help="fetch again even if already verified")
    c.add("verify", verify, "hlstudy data verify", "check the dataset folder against MANIFEST.sha256", data)
    p = c.add("quirks", quirks, "hlstudy data quirks", "list trajectories with time resets or a non-zero start", data)
    add_dataset_option(p)


def fetch(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data.fetch import fetch_dataset

    print(fetch_dataset(paths.demonstrations, source_dir=args.source, force=args.force))
    return 0


def verify(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data.fetch import verify_dataset

    result = verify_dataset(paths.demonstrations)
    print(f"{paths.demonstrations}: {result.summary()}")
    return 0 if result.ok else 1


def quirks(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data.demonstrations import find_time_quirks, load_demonstrations

    dataset(args, paths)
    found = find_time_quirks(load_demonstrations(paths.human))
    print(found.to_string(index=False) if len(found) else "no time quirks")
    return 0


def add_tables(c: Commands) -> None:
    p = c.add("tables", tables, "hlstudy tables --json")
    p.add_argument("--json", action="store_true", help="print the summaries as JSON instead")
    add_output_options(p)
    add_dataset_option(p)
    p.add_argument("--generated", metavar="DIR", type=input_path,
                   help="folder of generated RL_*.csv files (e.g. a retrained set)")


def tables(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.analyses.dataset_summary import dataset_summaries
    from hlstudy.data import load_demonstrations, load_generated
    from hlstudy.products.dataset_tables import dataset_tables
    from hlstudy.tables import write_tables

    state = dataset(args, paths)
    folder = requested_folder(args, paths, state)
    generated = load_generated(Path(args.generated) if args.generated else paths.generated)
    summaries = dataset_summaries(load_demonstrations(paths.human), generated)
    if args.json:
        print_json(summaries, state)
        return 0
    if folder is None:
        print_tables(dataset_tables(summaries))
        return 0
    print_written(write_tables(dataset_tables(summaries), folder))
    return 0


PARSERS = {"data": add_data, "tables": add_tables}
