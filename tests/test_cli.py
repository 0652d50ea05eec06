"""Every subcommand of the command line documents itself with an example."""

from __future__ import annotations

import argparse

from hlstudy.cli import build_parser


def _subcommands(parser: argparse.ArgumentParser, prefix: str = ""):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield f"{prefix}{name}", sub
                yield from _subcommands(sub, f"{prefix}{name} ")


def test_every_subcommand_has_help_with_an_example():
    found = dict(_subcommands(build_parser()))
    expected = {"data", "data fetch", "data verify", "data quirks", "tables", "cohort", "cohort add", "cohort list",
                "simulate", "ratings", "ratings describe", "model", "features", "link", "learn", "power", "figure",
                "report"}
    assert expected <= set(found)
    for name, parser in found.items():
        text = parser.format_help()
        assert "Example: hlstudy " in text, name
        assert len(parser.description or "") > 10, name
